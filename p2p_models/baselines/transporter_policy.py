"""TransporterNet-SE(3)'s action for a heightmap: the best pick, then the best place for it.

The pick is the argmax of the attention logits (cell and yaw bin); the place the argmax of the
transport logits for crops around that pick (cell and angle); z, roll and pitch are read out
at that place cell and angle (:mod:`p2p_models.baselines.transporter`,
:mod:`p2p_models.baselines.transporter_labels`).
"""

from __future__ import annotations

import numpy as np
import torch

from p2p_models.baselines.heightmap import Heightmap
from p2p_models.baselines.transporter import TransporterSE3
from p2p_models.baselines.transporter_labels import ANGLE_UNIT, Z_UNIT, crop_at, poses_of


@torch.no_grad()
def act(model: TransporterSE3, hmap: Heightmap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T_pick, a_insert, T_place)``: gripper poses (4, 4) and the unit insertion
    direction (3,), world frame (m)."""
    c, hm = model.cfg, hmap.config
    image = hmap.image()
    x = torch.from_numpy(image)
    pick = model.pick_logits(x)
    k, i, j = np.unravel_index(int(pick.argmax()), tuple(pick.shape))
    crop = torch.from_numpy(crop_at(image, (int(i), int(j)), c.crop_in))
    logits, key, query = model.transport(x, crop)
    r, pi, pj = np.unravel_index(int(logits.argmax()), tuple(logits.shape))
    z, roll, pitch = model.regress(key, query, torch.tensor([int(r)]), (int(pi), int(pj)),
                                   0)[:, 0, 0, 0].tolist()
    T_pick, T_place = poses_of((int(i), int(j)), int(k), (int(pi), int(pj)), int(r),
                               z * Z_UNIT + float(model.place_z), roll * ANGLE_UNIT,
                               pitch * ANGLE_UNIT, hmap.height, hm,
                               c.pick_rotations, c.rotations, float(model.pick_depth))
    return T_pick, T_place[:3, 2].copy(), T_place
