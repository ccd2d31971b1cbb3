"""Every bad input raises the documented exception with a message that says what to do,
never a crash and never a Rust panic's text."""

import numpy as np
import pytest

import graphsim
from conftest import ROOT

TC = graphsim.load("torque_converter")

BAD_CALLS = [
    ("unknown model", lambda: graphsim.load("torque_convertor"), graphsim.ModelError, "did you mean `torque_converter`"),
    ("unknown scenario", lambda: TC.simulate("paper-forwrd"), graphsim.UnknownNameError, "did you mean `paper-forward`"),
    ("unknown parameter", lambda: TC.simulate(params={"Rpp": 0.1}), graphsim.UnknownNameError, "did you mean `Rp`"),
    ("unknown input", lambda: TC.simulate(inputs={"pump_torq": 1.0}), graphsim.UnknownNameError, "did you mean `pump_torque`"),
    ("unknown state", lambda: TC.simulate(initial={"omega_q": 1.0}), graphsim.UnknownNameError, "omega_p"),
    ("unknown output", lambda: TC.simulate()["omgea_t"], graphsim.UnknownNameError, "did you mean `omega_t`"),
    ("unknown method", lambda: TC.simulate(method="rk45"), graphsim.UnknownNameError, "rkf45, dopri5, ros2"),
    ("negative rtol", lambda: TC.simulate(rtol=-1e-6), graphsim.SettingError, "rtol = -0.000001 must be a positive number"),
    ("end before start", lambda: TC.simulate(t_end=-1.0), graphsim.SettingError, "t_end = -1"),
    ("NaN parameter", lambda: TC.simulate(params={"Rp": float("nan")}), graphsim.SettingError, "Rp"),
    ("parameter not a number", lambda: TC.simulate(params={"Rp": "big"}), graphsim.SettingError, "params['Rp'] must be a number"),
    ("table times not increasing", lambda: TC.simulate(inputs={"pump_torque": ([0, 2, 1], [1, 2, 3])}), graphsim.SettingError, "increase strictly"),
    ("table lengths differ", lambda: TC.simulate(inputs={"pump_torque": ([0, 1], [1, 2, 3])}), graphsim.SettingError, "one length"),
    ("table of two-dimensional times", lambda: TC.simulate(inputs={"pump_torque": ([[0, 1]], [1, 2])}), graphsim.SettingError, "one-dimensional"),
    ("table of text", lambda: TC.simulate(inputs={"pump_torque": (["a", "b"], [1, 2])}), graphsim.SettingError, "must be numbers"),
    ("table with NaN", lambda: TC.simulate(inputs={"pump_torque": ([0, 1], [1, float("nan")])}), graphsim.SettingError, "finite"),
    ("input of the wrong kind", lambda: TC.simulate(inputs={"pump_torque": "high"}), graphsim.SettingError, "a number, a function of t"),
    ("function returning text", lambda: TC.simulate(inputs={"pump_torque": lambda t: "x"}), TypeError, ""),
    ("sensitivity to no parameter", lambda: TC.sensitivity(["Rz"]), graphsim.UnknownNameError, "Rp"),
    ("characteristic without one", lambda: graphsim.load("rotational_msd").characteristic(), graphsim.SettingError, "[characteristic]"),
    ("characteristic of NaN ratios", lambda: TC.characteristic([0.1, float("nan")]), graphsim.SettingError, "finite"),
    ("characteristic at speed 0", lambda: TC.characteristic(speed=0.0), graphsim.SettingError, "positive"),
    ("sweep of no parameter", lambda: graphsim.sweep(TC, "paper-forward", {"Rz": [1.0]}), graphsim.UnknownNameError, "it has rho"),
    ("sweep reporting no output", lambda: graphsim.sweep(TC, "paper-forward", {"Rp": [0.1]}, report=["nope"]), graphsim.UnknownNameError, "omega_p"),
    ("sweep of a NaN value", lambda: graphsim.sweep(TC, "paper-forward", {"Rp": [0.1, float("nan")]}), graphsim.SettingError, "not a finite number"),
    ("sweep on zero threads", lambda: graphsim.sweep(TC, "paper-forward", {"Rp": [0.1]}, threads=0), graphsim.SettingError, "at least 1"),
    ("sweep of something else", lambda: graphsim.sweep(TC, "paper-forward", [0.1, 0.2]), graphsim.SettingError, "grid_or_samples"),
    ("saving a generated model's equations", lambda: TC.save_equations("/tmp/never.json"), graphsim.SettingError, "interpreted=True"),
    ("equations file missing", lambda: graphsim.load_equations("/nonexistent/x.json"), graphsim.ModelError, "/nonexistent/x.json"),
]


@pytest.mark.parametrize("case,call,exception,fragment", BAD_CALLS, ids=[c[0] for c in BAD_CALLS])
def test_bad_input_raises_the_documented_exception(case, call, exception, fragment):
    with pytest.raises(exception) as caught:
        call()
    message = str(caught.value)
    assert fragment in message, message
    for panic_text in ("panicked", "RUST_BACKTRACE", "unwrap()", "src/"):
        assert panic_text not in message, message
    assert isinstance(caught.value, (graphsim.GraphsimError, TypeError))


def test_unknown_names_carry_the_valid_ones():
    with pytest.raises(graphsim.UnknownNameError) as caught:
        TC.simulate(params={"Rpp": 0.1})
    error = caught.value
    assert error.kind == "parameter" and error.name == "Rpp" and error.suggestion == "Rp"
    assert "Rt" in error.known
    assert isinstance(error, KeyError)


def test_an_invalid_model_file_lists_its_diagnostics_with_their_place(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[model]\nname = "bad"\n\n[nodes]\ng = { domain = "rotational", datum = true }\n\n'
        '[[edge]]\nid = "1"\ntype = "inertia"\nfrom = "a"\nto = "g"\nvalue = "1"\n'
    )
    with pytest.raises(graphsim.ModelError) as caught:
        graphsim.load(bad)
    diagnostics = caught.value.diagnostics
    assert diagnostics, "a diagnostic for the unknown node"
    first = diagnostics[0]
    assert first.severity == "error" and first.file == str(bad)
    assert first.line == 10 and first.edges == ["1"]
    assert "bad.toml:10" in str(caught.value)


def test_a_problem_inside_an_instance_names_the_instance_and_its_line(tmp_path):
    # The disk bound to the left port: the stage's spring then starts and ends at one node.
    stage = ROOT / "models" / "components" / "disk_stage.toml"
    (tmp_path / "disk_stage.toml").write_text(stage.read_text())
    parent = tmp_path / "parent.toml"
    parent.write_text(
        '[model]\nname = "parent"\n[inputs]\nT = { unit = "N*m" }\n[nodes]\n'
        'g = { domain = "rotational", datum = true }\n[[component]]\nname = "one"\n'
        'file = "disk_stage.toml"\ninputs = { tau = "T" }\n'
        'nodes = { ground = "g", left = "g", disk = "g" }\n'
    )
    with pytest.raises(graphsim.ModelError) as caught:
        graphsim.load(parent)
    spring = next(d for d in caught.value.diagnostics if d.edges == ["one.k"])
    assert spring.code == "self-loop" and spring.line == 7, "at the [[component]] line"
    (within,) = spring.within
    spring_line = stage.read_text().splitlines().index('id = "k"')  # the line after [[edge]]
    assert within.instance == "one" and within.file.endswith("disk_stage.toml")
    assert within.line == spring_line
    assert f"::: in one ({within.file}:{within.line}:1)" in str(caught.value)


@pytest.mark.parametrize(
    "content,fragment",
    [
        (b"not json", "not a graphsim equations file"),
        (b'{"format": "graphsim-equations", "version": 99, "model": "", "equations": {}}', "not a graphsim equations file"),
        (b"\xff\xfe", "not a graphsim equations file"),
    ],
)
def test_a_bad_equations_file_is_refused(tmp_path, content, fragment):
    path = tmp_path / "eq.json"
    path.write_bytes(content)
    with pytest.raises(graphsim.ModelError, match=fragment):
        graphsim.load_equations(path)


def test_an_equations_file_whose_ir_does_not_fit_is_refused(fig2_file, tmp_path):
    import json

    model = graphsim.load(fig2_file)
    good = tmp_path / "good.json"
    model.save_equations(good)
    data = json.loads(good.read_text())
    data["equations"]["parameters"] = data["equations"]["parameters"][:1]
    (tmp_path / "cut.json").write_text(json.dumps(data))
    with pytest.raises(graphsim.ModelError, match="do not fit|layout"):
        graphsim.load_equations(tmp_path / "cut.json")


def test_saving_equations_leaves_no_half_file(fig2_file, tmp_path):
    model = graphsim.load(fig2_file)
    with pytest.raises(OSError):
        model.save_equations(tmp_path / "missing-dir" / "eq.json")
    assert not (tmp_path / "missing-dir").exists()
    model.save_equations(tmp_path / "eq.json")
    assert [p.name for p in tmp_path.iterdir()] == ["eq.json"]


def test_hostile_equations_files_are_refused_or_run_never_crash(fig2_file, tmp_path):
    """Random damage to a saved file's IR (sizes, indices, kinds, values): each load is
    refused with ModelError or runs; nothing takes the interpreter down."""
    import json
    import random

    model = graphsim.load(fig2_file)
    good = tmp_path / "good.json"
    model.save_equations(good)
    original = json.loads(good.read_text())

    def leaves(node, path=()):
        if isinstance(node, dict):
            for k, v in node.items():
                yield from leaves(v, path + (k,))
        elif isinstance(node, list) and node:
            for i, v in enumerate(node):
                yield from leaves(v, path + (i,))
        else:
            yield path

    paths = list(leaves(original["equations"]))
    rng = random.Random(13)
    damage = [-1, 0, 2**40, 1e308, -1e308, "x", None, [], {}, True, 3]
    outcomes = {"refused": 0, "ran": 0, "failed run": 0}
    for k in range(300):
        data = json.loads(json.dumps(original))
        for _ in range(rng.randint(1, 3)):
            path = rng.choice(paths)
            node = data["equations"]
            for step in path[:-1]:
                node = node[step]
            node[path[-1]] = rng.choice(damage)
        target = tmp_path / f"damaged-{k}.json"
        target.write_text(json.dumps(data))
        try:
            damaged = graphsim.load_equations(target)
        except graphsim.ModelError:
            outcomes["refused"] += 1
            continue
        try:
            damaged.simulate("step", t_end=0.2)
            outcomes["ran"] += 1
        except graphsim.GraphsimError:
            outcomes["failed run"] += 1
    assert outcomes["refused"] > 100, outcomes
