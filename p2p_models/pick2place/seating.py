"""How deep a chosen placement goes: to the object's first contact along ``a_insert``.

A placement from a pixel (:func:`p2p_models.object.conversion.place_from_pixel`) fixes where the
object goes across the insertion direction; :func:`seat` then slides it along the direction
until it would come ``clearance`` short of the scene, checked on a narrow render of the
scene representation along the direction through the volume centre
(:meth:`p2p_models.pick2place.candidates.Candidates.render_patch`,
:func:`p2p_models.object.conversion.seat_along`), and ``press`` m further where the task's
insertion is a guarded move (block insertion: the reconstruction does not see the floor of a
20 mm deep slot, and the move stops at the real contact).

:func:`side_clear` asks of a seated placement whether it also leaves a gap around the
object to everything but the board it is set on: the object grown horizontally (to either
side and ahead) and upward, slid along the same render, must reach as deep as the object
itself. The board is level, so growing the object horizontally or up never meets it
sooner; what it meets sooner stands within the margin of the object's place or path
(clutter, the shelf's sides and back wall, its roof), and a placement that such a thing
stops, not the board, is released hovering before it. :func:`rests_low` asks the same
of the board from below: that the seated object's lowest modelled point is about as high
over the board as seating leaves it, not held up by the top of something else.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from p2p_models.object.conversion import contact_depth, seat_along
from p2p_models.pick2place.candidates import Candidates
from p2p_models.pick2place.labels import CLEARANCE
from p2p_models.pick2place.policy import Placement


def seat(p: Placement, c: Candidates, clearance: float = 0.005, press: float = 0.0
         ) -> Placement:
    """``p`` moved along its insertion direction to the object's first contact with the
    scene, less ``clearance`` (:func:`p2p_models.object.conversion.seat_along`, on a narrow
    render of ``c``'s scene along the direction through the volume centre), less the task's
    :attr:`Candidates.seat_gap`, then ``press`` m further (for a guarded insertion, which
    stops at the real contact)."""
    T_world_P, patch, intr = c.render_patch(p.T_world_O[:3, 3], p.a_insert)
    T_world_O = seat_along(p.T_world_O, c.tsdf.inside_points(), patch, intr, T_world_P,
                           clearance + c.seat_gap)
    T_world_O[:3, 3] += press * p.a_insert
    shift = T_world_O[:3, 3] - p.T_world_O[:3, 3]
    T_place = p.T_place.copy()
    T_place[:3, 3] += shift
    return replace(p, T_place=T_place, T_world_O=T_world_O)


SIDE_TOL = 0.003
"""Metres short of the object's own seating depth that the grown object may stop
(:func:`side_clear`): the render's pixels are 2.5 mm at the placement."""


def side_offsets(d: np.ndarray, margin: float) -> np.ndarray:
    """(4, 3) world offsets (m) of length ``margin``: horizontal and across the unit
    direction ``d`` to either side, horizontal ahead along ``d``, and upward perpendicular
    to ``d``; a vertical ``d`` gets its four horizontal sides."""
    d = np.asarray(d, float)
    side = np.cross(d, (0.0, 0.0, 1.0))
    if np.linalg.norm(side) < 1e-6:
        return margin * np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
    side /= np.linalg.norm(side)
    ahead = np.cross((0.0, 0.0, 1.0), side)  # horizontal, with d's horizontal part
    up = np.cross(side, d)
    up *= np.sign(up[2]) if up[2] != 0 else 1.0
    return margin * np.stack([side, -side, ahead, up / np.linalg.norm(up)])


def side_clear(p: Placement, c: Candidates, margin: float | None = None,
               tol: float = SIDE_TOL) -> bool:
    """Whether the seated placement ``p`` leaves ``margin`` m (default the candidates'
    :attr:`Candidates.side_margin`; 0: always) beside the object (module docstring): the
    object's inside points copied ``margin`` to each side, ahead and up
    (:func:`side_offsets`),
    slid along ``a_insert`` on the seating render, stop at most ``tol`` m sooner than the
    points themselves."""
    margin = c.side_margin if margin is None else margin
    if margin <= 0:
        return True
    T_world_P, patch, intr = c.render_patch(p.T_world_O[:3, 3], p.a_insert)
    R_P = T_world_P[:3, :3].T
    q = c.tsdf.inside_points() @ (R_P @ p.T_world_O[:3, :3]).T
    grown = np.concatenate([q + R_P @ o for o in side_offsets(p.a_insert, margin)])
    ray = np.array([0.0, 0.0, 1.0])
    own = contact_depth(ray, q, patch, intr, 0.0)
    return bool(contact_depth(ray, grown, patch, intr, 0.0) >= own - tol)


REST_TOL = 0.006
"""Metres over the expected gap that the seated object's lowest modelled point may hover
over the board (:func:`rests_low`)."""


def rests_low(p: Placement, c: Candidates, floor_z: float, tol: float = REST_TOL) -> bool:
    """Whether the seated placement ``p`` leaves the modelled object (its inside points)
    no higher over the board at world height ``floor_z`` (m) than seating leaves an object
    set on it: a voxel edge (the lowest centre over the surface), plus the seating gap
    (``CLEARANCE`` and :attr:`Candidates.seat_gap`) times ``a_insert``'s descent, plus
    ``tol``. Higher, something other than the board stopped it (the top of clutter under
    part of it): on held-out training scenes (``--split train --seed 2001``), round 10's
    checkpoint's choices in 3 episodes that ended ``unstable``, the object dropped 2-7 cm
    onto clutter, had their lowest point 31-64 mm over the board; in 3 successes 6, 7 and
    36 mm."""
    lowest = float((c.tsdf.inside_points() @ p.T_world_O[:3, :3].T)[:, 2].min()
                   + p.T_world_O[2, 3])
    gap = (CLEARANCE + c.seat_gap) * abs(float(p.a_insert[2]))
    return lowest - floor_z <= c.tsdf.config.voxel_size + gap + tol
