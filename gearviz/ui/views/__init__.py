"""What a session's result looks like: the linked physics figures (stiffness, waveform, spectrum), the lesson's
emphasis, the ranking, studies, top-features and Explore views, the measured record beside the model. Views read the
session state and write only their own plots' data.
"""
