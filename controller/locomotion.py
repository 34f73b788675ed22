"""The locomotion controller: 1, 3 or 6 chaotic CPGs, M-neuron synchronisation, motor
patterns, delay lines and joint mapping, one update at a time (amosii.md §1–6)."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from .cpg import GAIT_NAMES, ChaosCPG, validate_period
from .delay import TAU, TAU_L, LegDelayLines, leg_delays
from .layout import CTR_STANCE, LEGS, N_MOTORS, commands_to_joint_angles, premotor_to_commands, standing_commands
from .pattern import MotorPattern

#: Which legs each CPG owns, per grouping (amosii.md §5). CPG 0 is the master.
GROUPINGS: dict[int, tuple[tuple[str, ...], ...]] = {
    1: (LEGS,),
    3: (("RF", "LF"), ("RM", "LM"), ("RH", "LH")),
    6: tuple((leg,) for leg in LEGS),
}

#: VRN side inputs (I_right, I_left) per drive direction: −1 walks a side forward, +1 reverses it.
DRIVES: dict[str, tuple[float, float]] = {
    "forward": (-1.0, -1.0),
    "backward": (1.0, 1.0),
    "left": (-1.0, 1.0),
    "right": (1.0, -1.0),
}

_HIND = np.array([leg[1] == "H" for leg in LEGS])
_RIGHT = tuple(leg[0] == "R" for leg in LEGS)


@dataclass
class CPGModule:
    """One CPG with its motor pattern; a client also carries its M-neuron state."""

    cpg: ChaosCPG
    pattern: MotorPattern
    synchronized: bool = False


class LocomotionController:
    """AMOSII neural locomotion control with several chaotic CPGs.

    ``step()`` returns the 19 motor commands in AMOSII order, in [−1, 1]. Periods,
    synchronisation, chaos (period None), grouping and drive direction may change
    between any two updates. Same settings, same outputs, bit for bit.
    """

    def __init__(self, n_cpgs: int = 3, period: int | None = 4, tau: int = TAU, tau_l: int = TAU_L):
        if n_cpgs not in GROUPINGS:
            raise ValueError(f"n_cpgs must be 1, 3 or 6, got {n_cpgs!r}")
        self._initial_n_cpgs = n_cpgs
        self._initial_period = validate_period(period)
        self.delay_lines = LegDelayLines(leg_delays(tau, tau_l))
        self.motors = np.zeros(N_MOTORS)
        self.reset()

    # -- lifecycle ---------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the constructor's grouping and period, all clients synchronized."""
        self.modules = [
            CPGModule(ChaosCPG(self._initial_period), MotorPattern(), synchronized=i > 0)
            for i in range(self._initial_n_cpgs)
        ]
        self._set_grouping(self._initial_n_cpgs)
        self.I_right, self.I_left = DRIVES["forward"]
        self.drive = "forward"
        self.delay_lines.reset()
        self.t = 0
        self.premotor = np.zeros((6, 3))
        self.swing = np.zeros(6, dtype=bool)
        self.motors[:] = standing_commands()

    def _set_grouping(self, n_cpgs: int) -> None:
        self.groups = GROUPINGS[n_cpgs]
        owner = {leg: i for i, legs in enumerate(self.groups) for leg in legs}
        self.leg_cpg = tuple(owner[leg] for leg in LEGS)

    # -- settings ----------------------------------------------------------------------
    @property
    def n_cpgs(self) -> int:
        return len(self.modules)

    def _module(self, i: int) -> CPGModule:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < len(self.modules):
            raise IndexError(f"no CPG {i!r}: this network has CPGs 0..{len(self.modules) - 1}")
        return self.modules[i]

    def set_period(self, i: int, period: int | None) -> None:
        """Set CPG i's period (1..10, None = chaos); resets that CPG (amosii.md §1).

        A synchronized client keeps following the master; its own period applies once
        it is desynchronized.
        """
        self._module(i).cpg.period = period

    def set_synchronized(self, i: int, synchronized: bool) -> None:
        """Activate (True) or silence (False) client i's M-neuron (amosii.md §5).

        Desynchronizing starts the client's own chaos control afresh at its own period.
        """
        if i == 0:
            raise ValueError("CPG 0 is the master: it has no M-neuron")
        module = self._module(i)
        synchronized = bool(synchronized)
        if module.synchronized and not synchronized:
            module.cpg.reset()
        module.synchronized = synchronized

    def set_gait(self, period: int | None) -> None:
        """Every CPG to this period, all clients synchronized."""
        period = validate_period(period)
        for i, module in enumerate(self.modules):
            module.cpg.period = period
            module.synchronized = i > 0

    def set_network(self, n_cpgs: int) -> None:
        """Regroup live into 1, 3 or 6 CPGs.

        The CPG for each new group continues the old CPG that owned the group's first leg
        (a copy of it, so several groups may continue the same one); a copy of the master
        becomes a synchronized client. Delay lines belong to the legs and are kept.
        """
        if n_cpgs not in GROUPINGS:
            raise ValueError(f"cpgs must be 1, 3 or 6, got {n_cpgs!r}")
        if n_cpgs == self.n_cpgs:
            return
        old_owner = dict(zip(LEGS, self.leg_cpg))
        modules = []
        for g, legs in enumerate(GROUPINGS[n_cpgs]):
            source = old_owner[legs[0]]
            if g == 0:
                modules.append(self.modules[0])
                continue
            module = copy.deepcopy(self.modules[source])
            if source == 0:
                module.synchronized = True
            modules.append(module)
        self.modules = modules
        self._set_grouping(n_cpgs)

    def set_drive(self, direction: str) -> None:
        """forward, backward, left or right through the VRN side inputs (amosii.md §3)."""
        if direction not in DRIVES:
            raise ValueError(f"direction must be one of {', '.join(DRIVES)}, got {direction!r}")
        self.I_right, self.I_left = DRIVES[direction]
        self.drive = direction

    # -- the update --------------------------------------------------------------------
    def step(self) -> np.ndarray:
        """One controller update; returns the 19 motor commands as a new array (``motors``
        holds the same values), so ``[ctrl.step() for _ in range(n)]`` keeps n updates. The
        copy costs about 0.1 µs of the update's 20-45 µs (README, "The controller")."""
        master = self.modules[0]
        master.cpg.advance()
        outputs = []
        for module in self.modules:
            cpg = module.cpg
            if module is master:
                timebase = cpg
            elif module.synchronized:
                # The client follows the master's o1 and post-processes on its timebase.
                cpg.advance(master.cpg.o1)
                timebase = master.cpg
            else:
                cpg.advance()
                timebase = cpg
            outputs.append(
                module.pattern.step(
                    cpg.o1, cpg.o2, timebase.postprocessing_period, timebase.updates_since_reset,
                    self.I_right, self.I_left,
                )
            )
        entry = self.premotor
        for leg, owner in enumerate(self.leg_cpg):
            tc_right, tc_left, ctr, fti = outputs[owner]
            entry[leg, 0] = tc_right if _RIGHT[leg] else tc_left
            entry[leg, 1] = ctr
            entry[leg, 2] = fti
        delayed, previous_ctr = self.delay_lines.step(entry)
        signals = delayed.T.copy()  # (TC, CTr, FTi) × LEGS
        # A leg lifts only while its delayed CTr signal rises; otherwise it is held in
        # stance (amosii.md §4).
        rising = signals[1] > previous_ctr
        signals[1][~rising] = CTR_STANCE
        # Hind-leg FTi inverted: pushes the hind legs outwards (amosii.md §4).
        signals[2][_HIND] *= -1.0
        premotor_to_commands(signals, self.motors)
        self.swing = rising
        self.t += 1
        return self.motors.copy()

    @property
    def joint_targets(self) -> np.ndarray:
        """Target angles (rad, URDF joint frame, BJ last) for the last commands (amosii.md §6)."""
        return commands_to_joint_angles(self.motors)

    # -- observation -------------------------------------------------------------------
    def effective_period(self, i: int) -> int | None:
        """The period CPG i oscillates with: the master's while it is synchronized."""
        module = self._module(i)
        return self.modules[0].cpg.period if module.synchronized else module.cpg.period

    def cpg_status(self) -> list[dict]:
        """Per CPG: id, role, legs, period, synchronized, effective period, gait, μ, output, converged."""
        status = []
        for i, module in enumerate(self.modules):
            effective = self.effective_period(i)
            status.append(
                {
                    "id": i,
                    "role": "master" if i == 0 else "client",
                    "legs": list(self.groups[i]),
                    "period": module.cpg.period,
                    "synchronized": module.synchronized,
                    "effective_period": effective,
                    "gait": GAIT_NAMES.get(effective, "chaos" if effective is None else None),
                    "mu": module.cpg.mu,
                    "output": [module.cpg.o1, module.cpg.o2],
                    "sawtooth": list(module.pattern.c),
                    "converged": module.cpg.periodic_with(effective),
                }
            )
        return status
