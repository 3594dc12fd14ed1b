"""The page itself: the dashboard's template and layout, the page-side script and style sheet, the CSV downloads.
"""
