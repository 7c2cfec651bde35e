"""Pictures of stored episodes and captures (headless, matplotlib Agg).

``episode_sheet`` (``p2p-data show``: captures, object view, target and placements) and
``preview`` (a contact sheet of RGB and depth views).
"""
