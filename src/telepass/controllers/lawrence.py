"""Lawrence's (1993) four-channel two-port in closed form (research notes D.1), a check on the
two-port of the gain matrix of `telepass.controllers.four_channel` (tests compare the two).

Lawrence writes the chain with f_e, the force the slave applies to the environment; telepass's
F_e is the environment's force on the slave, F_e = -f_e (eq. 1). With Z_m = M_m s + B_m,
Z_s = M_s s + B_s, Z_cm = Z_m + C_m, Z_cs = Z_s + C_s and the commands of
`telepass.controllers.four_channel.four_channel_matrix`,

    F_m = -C_m v_m - C4 v_s + C6 F_h + C2 F_e,   F_s = C1 v_m - C_s v_s + C3 F_h + C5 F_e,

eq. (1) gives Lawrence's two equations

    Z_cm v_m + C4 v_s = (1 + C6) F_h - C2 f_e,   Z_cs v_s - C1 v_m = C3 F_h - (1 + C5) f_e,

and his hybrid matrix [F_h; -v_s] = H [v_m; f_e], D = (1 + C6) Z_cs - C3 C4:

    H11 = (Z_cm Z_cs + C1 C4) / D          H12 = (C2 Z_cs - (1 + C5) C4) / D
    H21 = -(C3 Z_cm + (1 + C6) C1) / D     H22 = ((1 + C5)(1 + C6) - C2 C3) / D

In telepass's (v_m, F_e) -> (F_h, v_s) the off-diagonal signs flip: h = [[H11, -H12],
[-H21, H22]]. Perfect transparency, Lawrence's H = [[0, 1], [-1, 0]], is h = [[0, -1], [1, 0]]
here (F_h = -F_e, v_s = v_m); it takes C1 = Z_cs, C4 = -Z_cm, C2 = 1 + C6, C3 = 1 + C5, and
C1 = Z_cs = M_s s + ... is an acceleration feed-forward, which PD-type blocks lack.
"""

from __future__ import annotations

import numpy as np

from telepass.analysis.twoport import Chain, _factors
from telepass.controllers.four_channel import FORCE_BLOCKS, PD_BLOCKS


def lawrence_hybrid(Z_m, Z_s, C_m, C_s, C1, C2, C3, C4, C5, C6) -> np.ndarray:
    """h (telepass's convention) of the four-channel chain, shape (..., 2, 2), elementwise."""
    Z_cm, Z_cs = Z_m + C_m, Z_s + C_s
    D = (1.0 + C6) * Z_cs - C3 * C4
    H11 = (Z_cm * Z_cs + C1 * C4) / D
    H12 = (C2 * Z_cs - (1.0 + C5) * C4) / D
    H21 = -(C3 * Z_cm + (1.0 + C6) * C1) / D
    H22 = ((1.0 + C5) * (1.0 + C6) - C2 * C3) / D
    shape = np.broadcast(H11, H12, H21, H22).shape
    h = np.empty(shape + (2, 2), dtype=complex)
    h[..., 0, 0], h[..., 0, 1], h[..., 1, 0], h[..., 1, 1] = H11, -H12, -H21, H22
    return h


def block_transfers(chain: Chain, blocks: dict, omega: np.ndarray) -> dict:
    """Each block as the transfer the chain's model gives it at s = jw: a PD block C on a
    velocity is hold (kv vel + kp pos), a force block hold c (`twoport.measurement_transfer`:
    continuous pos = 1/s, vel = hold = 1; sampled pos = 1/s, backward-difference vel
    D(e^{sT})/s, zero-order hold e^{-sT/2})."""
    s = 1j * np.asarray(omega, dtype=float)
    pos, vel, hold, _, _ = _factors(chain, s)
    out = {name: hold * (blocks[name].kv * vel + blocks[name].kp * pos)
           for name in PD_BLOCKS}
    for name in FORCE_BLOCKS:
        out[name] = hold * blocks[name]
    return out


def four_channel_hybrid(chain: Chain, blocks: dict, omega: np.ndarray) -> np.ndarray:
    """`lawrence_hybrid` of an undelayed chain with four-channel `blocks`
    (`telepass.controllers.four_channel.four_channel_blocks`), in the chain's model: it equals
    `twoport.hybrid(chain, omega)` when chain.G is the blocks' matrix (a test, to 1e-12)."""
    s = 1j * np.asarray(omega, dtype=float)
    c = block_transfers(chain, blocks, omega)
    return lawrence_hybrid(chain.M_m * s + chain.B_m, chain.M_s * s + chain.B_s, c["cm"],
                           c["cs"], c["c1"], c["c2"], c["c3"], c["c4"], c["c5"], c["c6"])
