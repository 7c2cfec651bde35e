"""Formats other tools read: captures as nerfstudio / instant-ngp ``transforms.json``."""

from p2p_data.interop.transforms_json import export_captures, import_captures

__all__ = ["export_captures", "import_captures"]
