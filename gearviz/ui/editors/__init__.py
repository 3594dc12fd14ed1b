"""The controls that change a session's inputs: the sidebar's scenario fields and conditions, the pit editor,
undo/redo, the propagation player, the Explore tab's sweep definition and the measured-record uploads. Each submits
to the session state once per action and shows a refusal at its field.
"""
