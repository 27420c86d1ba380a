"""The vector passivity functions as the n-DOF sites call them (`telepass.sim.nd.sites`,
`sense_nd` / `command_nd` under tdpc.energy = "total"): driven along one axis, a 3-DOF site
gives the 1-DOF site's packets, states and forces bit for bit, under every preset.

No plant: both sites are fed the same made-up motion and port forces along one axis (a random
smooth trajectory, plus a force that steps, so that the passivity controllers cut), each
command reading the other site's packet of `delay` samples before. The 1-DOF sites
(`telepass.sim.sites.sense` / `command`, parameters of the dof = 1 scenario) are the
reference; the 3-DOF ones (parameters of the same scenario at dof = 3) must equal them on
that axis and in energy channel 0, and hold exactly 0 elsewhere.
"""

import numpy as np
import pytest

from telepass.config.loading import load_scenario
from telepass.config.presets import PRESETS, resolve
from telepass.sim.nd.build import site_parameters_nd
from telepass.sim.nd.records import PacketND
from telepass.sim.nd.sites import SiteStateND, at_rest_nd, command_nd, initial_state_nd, sense_nd
from telepass.sim.sites import (
    Packet,
    SiteState,
    at_rest,
    command,
    initial_state,
    sense,
    site_parameters,
)

# the fields of a state / packet that are a vector (per axis); the others are energy channels
VECTOR_STATE = {"q_prev", "v_prev", "F_held", "delta", "F_before", "F_tlc", "v_pred",
                "v_mean"}
VECTOR_PACKET = {"q", "v", "F"}
T = 1e-3


def along(axis, x):
    return tuple(x if j == axis else 0.0 for j in range(3))


def expected_nd(one, cls, vectors, axis):
    """The n-DOF record a one-axis run must give: `one`'s values on `axis` (vectors) or
    channel 0 (energies), exactly 0.0 elsewhere."""
    values = {}
    for field in cls._fields:
        x = getattr(one, field)
        values[field] = x if field == "first" else along(axis if field in vectors else 0, x)
    return cls(**values)


def motion(n, seed):
    """Positions (m), velocities (m/s) and port forces (N) of both sites along one axis: the
    master on a random sine, the slave 80 ms behind its scaled image (so that its actuator
    works and its passivity controller cuts), each with encoder-like jitter."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T
    a, f, phase = rng.uniform(0.01, 0.04), rng.uniform(1.0, 4.0), rng.uniform(0, 6.3)
    out = []
    for scale_, lag in ((1.0, 0.0), (0.75, 0.08)):
        q = scale_ * a * np.sin(2 * np.pi * f * (t - lag) + phase) + rng.normal(0.0, 2e-5, n)
        F = rng.uniform(-3.0, 3.0) * np.sin(2 * np.pi * rng.uniform(0.2, 3.0) * t) + np.where(
            t > rng.uniform(0.1, 0.3), rng.uniform(-20.0, 20.0), 0.0)
        out.append((q, np.gradient(q, T), F))
    return out


def run(preset, axis, delay, seed, n=600, dof=3):
    """Drive the 1-DOF and the n-DOF sites with the same motion; assert every sample equal;
    return how many samples the passivity controllers changed a force."""
    sc1 = load_scenario("paper")
    sc3 = load_scenario("paper", [f"dof={dof}"])
    p1 = site_parameters(sc1, resolve(sc1.tdpc, preset))
    p3 = site_parameters_nd(sc3, resolve(sc3.tdpc, preset))
    (q_m, v_m, F_h), (q_s, v_s, F_e) = motion(n, seed)
    s1 = [initial_state(q_m[0]), initial_state(q_s[0])]
    s3 = [initial_state_nd(along(axis, q_m[0])), initial_state_nd(along(axis, q_s[0]))]
    sent1 = [[at_rest(q_m[0])], [at_rest(q_s[0])]]
    sent3 = [[at_rest_nd(along(axis, q_m[0]))], [at_rest_nd(along(axis, q_s[0]))]]
    acted = 0
    for k in range(n):
        for i, (q, v, F) in enumerate(((q_m, v_m, F_h), (q_s, v_s, F_e))):
            pk1 = sense(p1[i], s1[i], q[k], v[k], F[k], 0.0)
            pk3 = sense_nd(p3[i], s3[i], along(axis, q[k]), along(axis, v[k]),
                           along(axis, F[k]), (0.0, 0.0, 0.0))
            assert pk3 == expected_nd(pk1, PacketND, VECTOR_PACKET, axis), (k, i)
            sent1[i].append(pk1)
            sent3[i].append(pk3)
        for i in range(2):
            other = max(len(sent1[1 - i]) - 1 - delay, 0)  # 0: the at-rest packet
            own = len(sent1[i]) - 1
            state1, F1, P1 = command(p1[i], s1[i], sent1[i][own], sent1[1 - i][other])
            state3, F3, P3 = command_nd(p3[i], s3[i], sent3[i][own], sent3[1 - i][other])
            assert (F3, P3) == (along(axis, F1), along(axis, P1)), (k, i)
            assert state3 == expected_nd(state1._replace(xc=None), SiteStateND, VECTOR_STATE,
                                         axis), (k, i)
            acted += P1 != 0.0
            s1[i], s3[i] = state1, state3
    return acted


assert set(VECTOR_STATE) | {"xc"} <= set(SiteState._fields)
assert set(VECTOR_PACKET) <= set(Packet._fields)


@pytest.mark.parametrize("preset", [p for p in PRESETS if p != "none"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_one_axis_sites_are_the_1dof_sites(preset, axis):
    per_port = PRESETS[preset]["balance"] == "per-port"
    delay = 25 if per_port or PRESETS[preset]["balance"] == "two-layer" else 0
    acted = sum(run(preset, axis, delay, seed) for seed in (1, 2))
    assert acted > 50  # the passivity controllers did act on this motion


@pytest.mark.parametrize("preset", ["extended", "delayed", "two-layer"])
@pytest.mark.parametrize("axis", [0, 1])
def test_one_axis_of_a_2dof_site_is_the_1dof_site(preset, axis):
    # dof = 2: the z axis has no gains, no sensitivity and a 1 kg mass; it must not matter
    delay = 0 if PRESETS[preset]["balance"] == "single" else 25
    assert run(preset, axis, delay, 5, dof=2) > 50


def test_without_passivity_control_the_sites_are_the_1dof_sites():
    assert run("none", 0, 0, 3) == 0


def trace_nd(preset, direction, delay, seed, n=600):
    """The 3-DOF sites driven with `motion` along the unit vector `direction`: per sample and
    site, (packet, state, F, F_pas)."""
    sc3 = load_scenario("paper", ["dof=3"])
    p3 = site_parameters_nd(sc3, resolve(sc3.tdpc, preset))
    u = np.asarray(direction, dtype=float)

    def vec(x):
        return tuple(float(c) for c in x * u)

    (q_m, v_m, F_h), (q_s, v_s, F_e) = motion(n, seed)
    s3 = [initial_state_nd(vec(q_m[0])), initial_state_nd(vec(q_s[0]))]
    sent = [[at_rest_nd(vec(q_m[0]))], [at_rest_nd(vec(q_s[0]))]]
    out = []
    for k in range(n):
        for i, (q, v, F) in enumerate(((q_m, v_m, F_h), (q_s, v_s, F_e))):
            sent[i].append(sense_nd(p3[i], s3[i], vec(q[k]), vec(v[k]), vec(F[k]), (0.0,) * 3))
        for i in range(2):
            other = max(len(sent[1 - i]) - 1 - delay, 0)
            state, F3, P3 = command_nd(p3[i], s3[i], sent[i][-1], sent[1 - i][other])
            out.append((sent[i][-1], state, F3, P3))
            s3[i] = state
    return out


def close(a, b, rel=1e-9, floor=1e-12):
    return abs(a - b) <= rel * max(abs(b), floor)


@pytest.mark.parametrize("preset", ["standard", "extended", "delayed", "delayed-extended",
                                    "two-layer"])
def test_rotated_sites_rotate_their_vectors_and_keep_their_energies(preset):
    # isotropic devices and gains, no encoder steps, no force limit (the paper at dof = 3):
    # driven along a unit vector n instead of x, every vector is n times the x run's
    # x component, every energy (channel 0) the x run's, to 1e-9 relative (rounding only)
    delay = 0 if PRESETS[preset]["balance"] == "single" else 25
    n = np.array([0.48, -0.6, 0.64])  # |n| = 1: 0.2304 + 0.36 + 0.4096
    along_x = trace_nd(preset, (1.0, 0.0, 0.0), delay, 4)
    turned = trace_nd(preset, n, delay, 4)
    worst = 0.0
    for k, ((pk_x, st_x, F_x, P_x), (pk_n, st_n, F_n, P_n)) in enumerate(zip(along_x, turned,
                                                                            strict=True)):
        pairs = [(pk_x, pk_n, VECTOR_PACKET), (st_x, st_n, VECTOR_STATE)]
        for one, other, vectors in pairs:
            for field in one._fields:
                a, b = getattr(one, field), getattr(other, field)
                if field == "first":
                    assert a == b
                elif field in vectors:
                    size = max(abs(a[0]), 1e-12)
                    assert all(close(b[j], a[0] * n[j], floor=size) for j in range(3)), (
                        k, field, a, b)
                else:
                    assert close(b[0], a[0]) and b[1:] == (0.0, 0.0), (k, field, a, b)
                    worst = max(worst, abs(b[0] - a[0]) / max(abs(a[0]), 1e-12))
        for a, b in ((F_x, F_n), (P_x, P_n)):
            assert all(close(b[j], a[0] * n[j], floor=max(abs(a[0]), 1e-12)) for j in range(3))
    assert worst > 0.0  # the rotated run is not the same arithmetic (else nothing is shown)
