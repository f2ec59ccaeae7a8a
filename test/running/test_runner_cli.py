"""The in-process runner and the ``thymio-adapt`` command line: reproducibility, bags, errors."""

import json
import subprocess
import sys

import pytest

from thymio_adapt.bags.bagio import read_run
from thymio_adapt.cli import main
from thymio_adapt.config import config_from_dict
from thymio_adapt.records import StepKind
from thymio_adapt.running.runner import run_swarm
from thymio_adapt.studies.seed000.plugin import summary_results

SMALL = ["--evaluations", "4", "--set", "robots=3", "--quiet"]


def fitness_sequence(records):
    return [
        (r.robot, r.evaluation, int(r.step_kind), r.fitness, r.current_fitness) for r in records
    ]


def test_same_seed_same_run_other_seed_differs():
    cfg = config_from_dict(
        {
            "robots": 3,
            "evaluations": 12,
            "social": {"threshold": 0.0},
            "evolution": {"enabled": True, "lifetime": 4},
        }
    )
    a, b = run_swarm(cfg), run_swarm(cfg)
    assert fitness_sequence(a.records) == fitness_sequence(b.records)
    c = run_swarm(cfg.model_copy(update={"seed": 1}))
    assert fitness_sequence(c.records) != fitness_sequence(a.records)
    kinds = {r.step_kind for r in a.records}
    # evolution.initial_evaluation: uncounted (the original code's): a new individual's first
    # evaluation leaves no record; the learner's steps and the generations do
    assert StepKind.INDIVIDUAL in kinds and StepKind.INITIAL not in kinds
    assert {r.generation for r in a.records} == {0, 1, 2}
    counted = cfg.model_copy(
        update={"evolution": cfg.evolution.model_copy(update={"initial_evaluation": "counted"})}
    )
    d = run_swarm(counted)
    assert fitness_sequence(d.records) == fitness_sequence(run_swarm(counted).records)
    initial = [r for r in d.records if r.step_kind is StepKind.INITIAL]
    assert {(r.generation, r.age) for r in initial} == {(0, 1), (1, 1), (2, 1)}


def test_social_learning_happens_in_the_swarm():
    cfg = config_from_dict(
        {
            "robots": 4,
            "evaluations": 20,
            "social": {"threshold": 0.0, "rate": 1.0},
            "learning": {"reevaluation_rate": 0.0},
        }
    )
    records = run_swarm(cfg).records
    social = [r for r in records if r.step_kind is StepKind.SOCIAL]
    assert len(social) > 10  # robots evaluate what they heard from others
    il = run_swarm(
        cfg.model_copy(update={"social": cfg.social.model_copy(update={"enabled": False})})
    ).records
    assert not any(r.step_kind is StepKind.SOCIAL for r in il)


def test_run_writes_bags_and_summary_reproducibly(tmp_path, capsys):
    out1, out2, out3 = tmp_path / "one", tmp_path / "two", tmp_path / "three"
    for out, seed in ((out1, 3), (out2, 3), (out3, 4)):
        assert (
            main(
                [
                    "run",
                    "seed000_learning_il",
                    "seed000_learning_sl0",
                    "--reps",
                    "2",
                    "--seed",
                    str(seed),
                    "--out",
                    str(out),
                    *SMALL,
                ]
            )
            == 0
        )
    # the results are byte-identical; the provenance (each bag's: where, when, by which command) is
    # not
    assert summary_results(out1) == summary_results(out2)
    assert summary_results(out1) != summary_results(out3)
    summary = json.loads((out1 / "summary.json").read_text())
    assert sorted(summary["provenance"]["runs"]) == sorted(
        str(out1 / v / r)
        for v in ("seed000_learning_il", "seed000_learning_sl0")
        for r in ("rep00_seed3", "rep01_seed4")
    )
    for name in ("seed000_learning_il", "seed000_learning_sl0"):
        v = summary["variants"][name]
        assert v["n"] == 2
        low, high = v["final_fitness_ci90"]
        assert low <= v["final_fitness_mean"] <= high
    assert (out1 / "fitness.png").stat().st_size > 10_000
    bag = out1 / "seed000_learning_sl0" / "rep01_seed4"
    run = read_run(bag)
    assert run.config.seed == 4 and run.config.repetitions == 1 and run.config.robots == 3
    assert len(run.fitness) == 3 * 4 and run.memomes
    # the bag's own configuration re-runs it exactly
    assert fitness_sequence(run_swarm(run.config).records) == fitness_sequence(
        sorted(run.fitness, key=lambda r: (r.evaluation, r.robot))
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (
            ["--set", "social.treshold=0.3"],
            "social.treshold: unknown key; allowed: enabled, rate, threshold",
        ),
        (["--set", "robots=many"], "robots: Input should be a valid integer"),
        (
            ["--set", "learning.reevaluation_rate=2"],
            "learning.reevaluation_rate: Input should be less than or equal to 1",
        ),
        (
            ["--evaluations", "0"],
            "argument --evaluations: must be at least 1, not 0",
        ),  # cli_checks (issue 9)
    ],
)
def test_bad_configuration_stops_before_any_simulation(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    try:  # bad arguments stop in argparse (exit 2), bad configurations in main (returns 2)
        code = main(["run", "seed000_learning_il", "--out", str(out), "--quiet", *args])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_unreadable_config_file_exits_non_zero(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [6\n")
    res = subprocess.run(
        [sys.executable, "-m", "thymio_adapt.cli", "run", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and "not valid YAML" in res.stderr
    assert not (tmp_path / "o").exists()


def test_analyze_reads_the_bags_of_a_run(tmp_path):
    assert (
        main(
            [
                "run",
                "seed000_evolution_sl30",
                "--reps",
                "2",
                "--out",
                str(tmp_path / "r"),
                "--evaluations",
                "6",
                "--set",
                "evolution.lifetime=3",
                "--set",
                "robots=3",
                "--quiet",
            ]
        )
        == 0
    )
    assert main(["analyze", str(tmp_path / "r"), "--out", str(tmp_path / "a")]) == 0
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    # --set evolution.lifetime=3 makes another variant, named after the change (issue 12)
    assert list(summary["variants"]) == ["seed000_evolution_sl30__evolution.lifetime-3"]
    v = summary["variants"]["seed000_evolution_sl30__evolution.lifetime-3"]
    assert v["generations"] == [0, 1]
    for fig in ("fitness.png", "generation_fitness.png", "active_sensors.png", "agreement.png"):
        assert (tmp_path / "a" / fig).stat().st_size > 10_000


def test_the_command_line_starts_without_the_heavy_modules():
    """A Ctrl-C while the tool starts meets main()'s guard, not an import at module level."""
    code = (
        "import sys, thymio_adapt.cli; "
        "print(sorted(m for m in sys.modules if m.startswith(('thymio_adapt.config', 'numba', "
        "'rclpy', 'thymio_adapt.studies'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_ctrl_c_while_the_plug_ins_load_is_an_interruption_not_a_traceback():
    code = (
        "import sys, types\n"
        "class Loading(types.ModuleType):\n"
        "    def __getattr__(self, name):\n"
        "        raise KeyboardInterrupt  # the signal arrives while the plug-ins import\n"
        "sys.modules['thymio_adapt.config'] = Loading('thymio_adapt.config')\n"
        "from thymio_adapt.cli import main\n"
        "sys.exit(main(['list']))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 130 and out.stderr.strip() == "thymio-adapt: interrupted"
