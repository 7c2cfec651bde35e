"""How deep a chosen placement goes: to the object's first contact along ``a_insert``.

A placement from a pixel (:func:`p2p_models.object.conversion.place_from_pixel`) fixes where the
object goes across the insertion direction; :func:`seat` then slides it along the direction
until it would come ``clearance`` short of the scene, checked on a narrow render of the
scene representation along the direction through the volume centre
(:meth:`p2p_models.pick2place.candidates.Candidates.render_patch`,
:func:`p2p_models.object.conversion.seat_along`), and ``press`` m further where the task's
insertion is a guarded move (block insertion: the reconstruction does not see the floor of a
20 mm deep slot, and the move stops at the real contact).
"""

from __future__ import annotations

from dataclasses import replace

from p2p_models.object.conversion import seat_along
from p2p_models.pick2place.candidates import Candidates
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
