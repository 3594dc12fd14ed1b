"""One browser session's store and what travels with it: the param state every component reads (scenario, result,
refusals), the undo history, the link (scenario and view in the URL) and the words the page uses for fields and
refusals.
"""
