"""Pictures of stored episodes and captures (headless, matplotlib Agg).

``episode_sheet`` (``p2p-data show``: captures, object view, target and placements) and
``preview`` (a contact sheet of RGB and depth views).
"""

from p2p_data.viz.episode_sheet import episode_sheet, grid_sheet
from p2p_data.viz.preview import save_capture_sheet

__all__ = ["episode_sheet", "grid_sheet", "save_capture_sheet"]
