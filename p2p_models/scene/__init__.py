"""Scene representations fitted to the captures, rendering depth along any direction.

``representation`` (the interface, the oracle and the TSDF backend), ``nerf`` (a
depth-supervised NeRF) and ``views`` (insertion directions and the views along them).
"""
