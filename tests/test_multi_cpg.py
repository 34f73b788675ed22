"""Several CPGs and the M-neuron (amosii.md §5, the paper's eq. 5–6 and Fig. 7)."""

import numpy as np
import pytest

from controller import LocomotionController

GAITS = (4, 5, 6, 8, 9)


def test_synchronized_client_copies_the_master_exactly():
    ctrl = LocomotionController(n_cpgs=3, period=4)
    for _ in range(2000):
        ctrl.step()
        master, middle, hind = (m.cpg for m in ctrl.modules)
        assert middle.o1 == master.o1 and hind.o1 == master.o1


def test_desynchronized_client_oscillates_at_its_own_period():
    """Fig. 7(b): master at period 4, client at period 5."""
    ctrl = LocomotionController(n_cpgs=3, period=4)
    ctrl.set_period(1, 5)
    ctrl.set_synchronized(1, False)
    x1 = []
    for _ in range(6000):
        ctrl.step()
        x1.append([m.cpg.o1 for m in ctrl.modules])
    x1 = np.array(x1)[-500:]
    master, client, synced = x1.T
    assert ctrl.modules[0].cpg.minimal_period() == 4
    assert ctrl.modules[1].cpg.minimal_period() == 5
    assert np.max(np.abs(client[5:] - client[:-5])) < 1e-9
    assert np.max(np.abs(client[4:] - client[:-4])) > 1e-2
    assert np.array_equal(synced, master)
    status = ctrl.cpg_status()
    assert [s["effective_period"] for s in status] == [4, 5, 4]
    assert all(s["converged"] for s in status)


@pytest.mark.parametrize("n_cpgs", (3, 6))
@pytest.mark.parametrize("period", GAITS)
def test_all_synchronized_equals_the_single_cpg_controller(n_cpgs, period):
    """Identical commands once the master has converged.

    A client couples only its first neuron: its o2 = σ(w21·o1 + θ2) lacks the master's
    control input I2, so while the master's chaos control still acts (the first few
    hundred updates) a client's second sawtooth, and through the PSN the commands, can
    differ slightly. Afterwards the two controllers agree bit for bit.
    """
    single = LocomotionController(n_cpgs=1, period=period)
    multi = LocomotionController(n_cpgs=n_cpgs, period=period)
    early = []
    for t in range(3000):
        a = single.step()
        b = multi.step()
        if t < 400:
            early.append(np.max(np.abs(a - b)))
        else:
            assert np.array_equal(a, b), f"update {t}"
    assert max(early) < 0.05


def test_regrouping_keeps_the_commands_continuous_and_synchronized():
    single = LocomotionController(n_cpgs=1, period=8)
    ctrl = LocomotionController(n_cpgs=1, period=8)
    for _ in range(500):
        single.step(), ctrl.step()
    for n in (3, 6, 3, 1, 6):
        ctrl.set_network(n)
        assert ctrl.n_cpgs == n
        for _ in range(100):
            assert np.array_equal(single.step(), ctrl.step())
    assert [s["legs"] for s in ctrl.cpg_status()] == [[leg] for leg in ("RF", "RM", "RH", "LF", "LM", "LH")]


def test_master_has_no_m_neuron_and_unknown_cpgs_are_refused():
    ctrl = LocomotionController(n_cpgs=3)
    with pytest.raises(ValueError, match="master"):
        ctrl.set_synchronized(0, False)
    with pytest.raises(IndexError):
        ctrl.set_period(3, 4)
    with pytest.raises(ValueError):
        ctrl.set_network(2)
    with pytest.raises(ValueError, match="direction"):
        ctrl.set_drive("sideways")


def random_live_changes(seed: int, n_updates: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ctrl = LocomotionController(n_cpgs=3, period=4)
    out = np.empty((n_updates, 19))
    for t in range(n_updates):
        if rng.random() < 0.02:
            action = rng.integers(5)
            i = int(rng.integers(ctrl.n_cpgs))
            if action == 0:
                ctrl.set_period(i, [None, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10][rng.integers(11)])
            elif action == 1 and i > 0:
                ctrl.set_synchronized(i, bool(rng.integers(2)))
            elif action == 2:
                ctrl.set_network(int(rng.choice([1, 3, 6])))
            elif action == 3:
                ctrl.set_drive(str(rng.choice(["forward", "backward", "left", "right"])))
            else:
                ctrl.set_gait([None, 4, 5, 6, 8, 9][rng.integers(6)])
        out[t] = ctrl.step()
    return out


def test_live_changes_keep_commands_finite_in_range_and_deterministic():
    a = random_live_changes(seed=7, n_updates=20000)
    assert np.all(np.isfinite(a))
    assert a.min() >= -1.0 and a.max() <= 1.0
    assert a.std(axis=0)[:18].min() > 0.01  # every leg joint kept moving
    assert np.array_equal(a, random_live_changes(seed=7, n_updates=20000))
