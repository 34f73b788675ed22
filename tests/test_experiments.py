"""server.experiments: settings validation, outputs (CSV, PNG, markdown, JSON), worker
processes, and a reduced Fig. 10 run on real physics (paper §IV, amosii.md §9)."""

from __future__ import annotations

import csv
import json

import pytest

from server.cli import main as cli_main
from server.experiments import EXPERIMENTS, TrialSettings, conditions_for, run_experiment, run_trial

SHORT = {"distance_m": 0.3, "max_time_s": 8.0, "settle_s": 1.0}


@pytest.mark.parametrize(
    "data, field",
    [
        ({"n_cpgs": 4}, "n_cpgs"),
        ({"periods": [4, 11, 4]}, "periods"),
        ({"periods": [4, 4]}, "periods"),
        ({"synchronized": [True]}, "synchronized"),
        ({"damage": {"XX": "lifted"}}, "damage"),
        ({"damage": {"RF": "broken"}}, "damage"),
        ({"distance_m": -1}, "distance_m"),
        ({"drive": "up"}, "drive"),
        ({"sim": {"gravity": 1}}, "sim"),
        ({"sim": {"solver_iterations": 2.5}}, "solver_iterations"),
        ({"sim": {"physics_dt_s": -1}}, "physics_dt_s"),
        ({"sim": {"friction": 1.0}}, "friction"),
        ({"physics": {"contact.friction": -1}}, "contact.friction"),
        ({"physics": {"servo.torque": 2.9}}, "servo.torque"),
        ({"physics": [1]}, "physics"),
        ({"engine": "ode"}, "engine"),
        ({"path_every": 0}, "path_every"),
        ({"settle_s": float("inf")}, "settle_s"),
        ({"tau_l": 10**12}, "tau_l"),
        ({"warmup_updates": 10**12}, "warmup_updates"),
        ({"max_time_s": 1e308}, "max_time_s"),
        ({"sim": {"control_dt_s": 1e-12}}, "control_dt_s"),
        ({"sim": {"physics_dt_s": 0.03}}, "physics_dt_s"),
        ({"colour": "red"}, "unknown"),
    ],
)
def test_bad_settings_name_the_field(data, field):
    with pytest.raises(ValueError, match=field):
        TrialSettings.from_dict(data)


def test_settings_round_trip():
    s = TrialSettings.from_dict({"n_cpgs": 3, "periods": [8, 5, None], "synchronized": [False, True],
                                 "damage": {"RF": "ctr_locked"}, "distance_m": 1.5})
    assert s.periods == (8, 5, None) and s.damage == (("RF", "ctr_locked"),)
    assert TrialSettings.from_dict(s.to_dict()) == s


def test_experiment_names_and_errors():
    assert set(EXPERIMENTS) == {"gaits", "fig10", "fig12", "fig13", "custom"}
    assert list(conditions_for("fig10")) == ["middle P4", "middle P5", "middle P6", "middle P8"]
    with pytest.raises(ValueError, match="experiment"):
        run_experiment("fig99")
    with pytest.raises(ValueError, match="settings"):
        run_experiment("custom")
    with pytest.raises(ValueError, match="trials"):
        run_experiment("gaits", trials=0)
    with pytest.raises(ValueError, match="overrides"):
        conditions_for("fig12", overrides={"speed": 2})
    with pytest.raises(ValueError, match="distance_m"):
        conditions_for("fig12", overrides={"distance_m": 0})


def test_overrides_are_json_like_and_keep_each_condition():
    solver = {"solver_iterations": 40, "physics_dt_s": 0.001}
    plain, overridden = conditions_for("fig13"), conditions_for("fig13", overrides={"sim": solver, "distance_m": 1.0})
    for label, s in overridden.items():
        assert dict(s.sim) == solver and s.distance_m == 1.0
        assert (s.periods, s.synchronized, s.damage) == (plain[label].periods, plain[label].synchronized, plain[label].damage)
    with pytest.raises(ValueError, match="sim"):
        conditions_for("fig13", overrides={"sim": [1, 2]})


def test_custom_run_writes_every_output(tmp_path):
    progress = []
    result = run_experiment(
        "custom", trials=2, seed=5, settings={"periods": [4, 4, 4], **SHORT}, out_dir=tmp_path, workers=1,
        progress=lambda done, total: progress.append((done, total)),
    )
    assert progress == [(1, 2), (2, 2)]
    assert [t["seed"] for t in result.trials] == [5, 6]
    assert all(t["arrived"] and t["distance_m"] == pytest.approx(0.3) for t in result.trials)
    # Two seeds, two perturbations: the trials differ.
    assert result.trials[0]["lateral_deviation_m"] != result.trials[1]["lateral_deviation_m"]
    with open(result.csv) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and rows[0]["condition"] == "custom"
    for png in result.figures:
        with open(png, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert "| custom | 2/2 |" in result.table_md
    assert json.loads(json.dumps(result.to_dict()))["summary"]["custom"]["arrived"] == 2


def test_worker_processes_give_the_same_trials():
    settings = {"periods": [4, 4, 4], **SHORT}
    inline = run_experiment("custom", trials=2, seed=1, settings=settings, workers=1)
    pooled = run_experiment("custom", trials=2, seed=1, settings=settings, workers=2)
    assert pooled.trials == inline.trials


def test_cli_runs_an_experiment(tmp_path, capsys):
    code = cli_main(["experiment", "custom", "--trials", "1", "--workers", "1", "--out", str(tmp_path),
                     "--settings", json.dumps({"periods": [4, 4, 4], **SHORT})])
    assert code == 0
    assert (tmp_path / "custom_trials.csv").exists() and (tmp_path / "custom_table.md").exists()
    assert "| custom | 1/1 |" in capsys.readouterr().out
    assert cli_main(["experiment", "custom", "--out", str(tmp_path), "--settings", "{\"periods\": 3}"]) == 2


def test_cli_numerics_and_physics_apply_to_every_trial(tmp_path, capsys):
    def deviation(*extra: str) -> float:
        out = tmp_path / str(len(extra))
        code = cli_main(["experiment", "custom", "--trials", "1", "--workers", "1", "--out", str(out),
                         "--settings", json.dumps({"periods": [4, 4, 4], **SHORT}), *extra])
        assert code == 0
        [row] = json.loads((out / "custom_result.json").read_text())["trials"]
        return row["lateral_deviation_m"]

    plain = deviation()
    assert deviation("--sim", json.dumps({"physics_dt_s": 0.001})) != plain
    assert deviation("--physics", json.dumps({"servo.stiffness_nm_per_rad": 60.0})) != plain
    assert cli_main(["experiment", "fig10", "--out", str(tmp_path), "--sim", "{\"solver_iterations\": 0}"]) == 2
    assert "solver_iterations" in capsys.readouterr().err
    assert cli_main(["experiment", "fig10", "--out", str(tmp_path), "--physics", "{\"foot.travel_m\": 0}"]) == 2
    assert "foot.travel_m" in capsys.readouterr().err


def test_reduced_fig10_orders_the_curvature():
    """Fig. 10: with LM, RF, RH CTr-locked and every CPG at period 8 (synchronized) the robot
    turns toward its weaker right side; a desynchronized, faster middle CPG (4, 5 or 6)
    bends the path back to the left (paper §IV.A). Heading change per metre of the
    unperturbed robot over 0.6 m.

    The order among 4, 5 and 6 (4 bends furthest left) shows in this model in five-trial
    means at 2 m and in 4 of 5 trials (docs/simulation.md), not reliably in one short
    run, so it is not asserted here.
    """
    turn = {}
    overrides = {"distance_m": 0.6, "max_time_s": 80.0, "perturbation": None}
    for label, settings in conditions_for("fig10", overrides=overrides).items():
        result = run_trial(settings, seed=0)
        assert result.arrived, (label, result.outcome)
        turn[label] = result.heading_change_deg / result.distance_m
    assert turn["middle P8"] < 0, turn
    assert min(turn["middle P4"], turn["middle P5"], turn["middle P6"]) > turn["middle P8"] + 5.0, turn
