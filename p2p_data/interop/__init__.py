"""Formats other tools read: captures as nerfstudio / instant-ngp ``transforms.json``."""
