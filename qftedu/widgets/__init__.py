"""The course's kernel widgets (ipywidgets controls + ipympl figures, updated in place)."""
from .nichols_explorer import NicholsExplorer
from .stability_explorer import PRESETS, StabilityExplorer

__all__ = ["NicholsExplorer", "StabilityExplorer", "PRESETS"]
