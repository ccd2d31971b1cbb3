"""graphsim's FMUs checked by an independent importer, FMPy.

Run by `generated/cli/tests/fmu_export.rs`, which exports the FMUs with `graphsim fmu` and
writes graphsim's own runs of the same scenarios into a JSON file (the references):

    python check_fmus.py references.json

Every check prints one line; any failure makes the exit status 1.
"""

import ctypes
import json
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Model
from fmpy.validation import validate_fmu
from fmpy import extract

FAILURES = []


def check(name, ok, detail):
    print(("ok    " if ok else "FAIL  ") + name + ": " + detail, flush=True)
    if not ok:
        FAILURES.append(name)


def relative(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def table(rows, names):
    """A structured input signal for FMPy from rows of (t, value, ...)."""
    return np.array([tuple(r) for r in rows], dtype=[("time", float)] + [(n, float) for n in names])


def first_change(result, variable):
    values = result[variable]
    changed = np.nonzero(values[1:] != values[:-1])[0]
    return None if len(changed) == 0 else changed[0] + 1


def validation(fmus):
    for path in fmus:
        problems = validate_fmu(path)
        check("validate " + path.split("/")[-1], not problems, "; ".join(problems) or "no problems")


def structured(case):
    """A model of components: its FMU declares FMI's structured names, which an importer
    shows as a tree of instances."""
    description = read_model_description(case["fmu"])
    check("structured naming convention", description.variableNamingConvention == "structured",
          description.variableNamingConvention)
    names = {v.name for v in description.modelVariables}
    missing = [n for n in case["names"] if n not in names]
    check("structured names", not missing, f"missing {missing}" if missing else ", ".join(case["names"]))


def paper_forward(case):
    """The paper's run through the FMU exported from the scenario, and through the one
    exported plain (`graphsim fmu torque_converter`) with the scenario's start values given
    by FMPy."""
    signal = table(case["inputs"], case["input_names"])
    for label, kind, tolerance, extra in [
        ("ModelExchange", "ModelExchange", 1e-3, {"fmu": case["fmu"]}),
        ("CoSimulation", "CoSimulation", 5e-4, {"fmu": case["fmu"], "early_return_allowed": True}),
        ("CoSimulation with Dopri5 (solver.method = 2)", "CoSimulation", 5e-4,
         {"fmu": case["fmu"], "early_return_allowed": True, "start_values": {"solver.method": 2}}),
        ("ModelExchange (plain FMU, start values from FMPy)", "ModelExchange", 1e-3,
         {"fmu": case["plain"], "start_values": case["start_values"]}),
    ]:
        fmu = extra.pop("fmu")
        result = simulate_fmu(
            fmu, fmi_type=kind, stop_time=case["stop_time"], input=signal,
            relative_tolerance=1e-8, output_interval=1e-3,
            output=["omega_p", "omega_t", "omega_s", "Q", "speed_ratio", "mode.22"], **extra)
        kind = label
        k = first_change(result, "mode.22")
        if k is None:
            check(kind + " paper-forward coupling", False, "the stator never freed")
            continue
        t_unlock, ratio = result["time"][k], result["speed_ratio"][k]
        check(kind + " paper-forward coupling time", relative(t_unlock, case["unlock_time"]) < tolerance,
              f"{t_unlock:.6f} s against graphsim's {case['unlock_time']:.6f} s")
        check(kind + " paper-forward coupling speed ratio",
              relative(ratio, case["unlock_speed_ratio"]) < tolerance,
              f"{ratio:.6f} against {case['unlock_speed_ratio']:.6f}")
        for name, value in case["final"].items():
            got = result[name][-1]
            check(f"{kind} paper-forward {name} at the stop time", relative(got, value) < tolerance,
                  f"{got:.6f} against {value:.6f}")


def engine_braking(case):
    signal = table(case["inputs"], case["input_names"])
    result = simulate_fmu(case["fmu"], fmi_type="ModelExchange", stop_time=case["t_end"], input=signal,
                          relative_tolerance=1e-9, output_interval=1e-3, output=["Q", "mode.flow"])
    flow, time = result["mode.flow"], result["time"]
    reversals = [time[i] for i in range(1, len(flow)) if flow[i] != flow[i - 1]]
    want = case["reversals"]
    check("ModelExchange engine-braking reversal count", len(reversals) == len(want),
          f"{len(reversals)} flow reversals, graphsim {len(want)}")
    if len(reversals) == len(want):
        worst = max(abs(a - b) for a, b in zip(reversals, want))
        check("ModelExchange engine-braking reversal times", worst < 1e-3,
              f"largest difference {worst:.2e} s over {len(want)} reversals")


def grid(case):
    signal = table(case["inputs"], case["input_names"]) if case["inputs"] else None
    reference_t = np.array(case["t"])
    for kind in ["ModelExchange", "CoSimulation"]:
        result = simulate_fmu(case["fmu"], fmi_type=kind, stop_time=case["t_end"], input=signal,
                              relative_tolerance=1e-11, output_interval=case["step"],
                              output=list(case["outputs"]))
        for name, values in case["outputs"].items():
            values = np.array(values)
            # The FMU's samples at graphsim's grid (ME records events twice; the last
            # sample at a time is the one after it).
            got = np.interp(reference_t, result["time"], result[name])
            error = np.max(np.abs(got - values)) / np.max(np.abs(values))
            check(f"{kind} {case['name']} {name}", error < 1e-6,
                  f"largest difference {error:.2e} of the peak over {len(values)} points")


def jacobians(case):
    """Directional and adjoint derivatives (of the state derivatives and the outputs, by
    the states and the inputs) against central differences, at states in each mode."""
    description = read_model_description(case["fmu"])
    by_name = {v.name: v for v in description.modelVariables}
    x_vrs = [d.variable.derivative.valueReference for d in description.derivatives]
    dx_vrs = [d.variable.valueReference for d in description.derivatives]
    u_vrs = [v.valueReference for v in description.modelVariables if v.causality == "input"]
    y_vrs = [o.variable.valueReference for o in description.outputs if o.variable.type == "Float64"]
    mode_vrs = [by_name[n].valueReference for n in case["mode_outputs"]]
    n = len(x_vrs)
    unknowns, knowns = dx_vrs + y_vrs, x_vrs + u_vrs
    unzipped = extract(case["fmu"])
    seen = {}
    nonzero = set()
    for start in case["starts"]:
        fmu = FMU3Model(guid=description.guid, unzipDirectory=unzipped,
                        modelIdentifier=description.modelExchange.modelIdentifier, instanceName="jacobian")
        fmu.instantiate()
        fmu.enterInitializationMode()
        for name, value in start.items():
            fmu.setFloat64([by_name[name].valueReference], [value])
        fmu.exitInitializationMode()
        fmu.updateDiscreteStates()
        fmu.enterContinuousTimeMode()
        mode = tuple(fmu.getInt32(mode_vrs))
        x = np.array(fmu.getFloat64(x_vrs))
        u = np.array(fmu.getFloat64(u_vrs))
        exact = np.array([fmu.getDirectionalDerivative(unknowns, [k], [1.0]) for k in knowns]).T
        differences = np.zeros_like(exact)
        point = np.concatenate([x, u])
        for j in range(len(knowns)):
            h = 1e-6 * max(1.0, abs(point[j]))
            values = []
            for sign in (1, -1):
                moved = point.copy()
                moved[j] += sign * h
                fmu.setContinuousStates(moved[:n].ctypes.data_as(ctypes.POINTER(ctypes.c_double)), n)
                fmu.setFloat64(u_vrs, list(moved[n:]))
                values.append(np.array(fmu.getFloat64(unknowns)))
            differences[:, j] = (values[0] - values[1]) / (2 * h)
        fmu.setContinuousStates(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), n)
        fmu.setFloat64(u_vrs, list(u))
        seed = np.linspace(0.5, 1.5, len(unknowns))
        adjoint = np.array(fmu.getAdjointDerivative(unknowns, knowns, list(seed), len(knowns)))
        # Each row against its own size: the rows (rates, torques, pressures) differ by
        # orders of magnitude.
        scale = np.maximum(np.max(np.abs(differences), axis=1, keepdims=True), 1e-12)
        worst = np.max(np.abs(exact - differences) / scale)
        adjoint_error = np.max(np.abs(adjoint - seed @ exact)) / max(np.max(np.abs(seed @ exact)), 1e-300)
        fmu.terminate()
        fmu.freeInstance()
        seen.setdefault(mode, []).append((worst, adjoint_error))
        nonzero.update(zip(*np.nonzero(exact)))
    for mode, errors in sorted(seen.items()):
        worst = max(e for e, _ in errors)
        adjoint = max(a for _, a in errors)
        check(f"directional derivatives in mode {mode}", worst < 1e-6 and adjoint < 1e-9,
              f"{len(errors)} states, {len(unknowns)} unknowns by {len(knowns)} knowns: largest difference "
              f"from central differences {worst:.1e} of the row's size, adjoint against directional {adjoint:.1e}")
    declared = declared_dependencies(case["fmu"])
    undeclared = sorted({(unknowns[r], knowns[c]) for r, c in nonzero
                         if declared.get(unknowns[r]) is not None and knowns[c] not in declared[unknowns[r]]})
    check("the model structure's dependencies hold every derivative that is not zero", not undeclared,
          f"{len(nonzero)} (unknown, known) pairs not zero somewhere, undeclared: {undeclared or 'none'}")
    several = all(len(errors) >= 3 for errors in seen.values())
    check("directional derivatives cover every mode", len(seen) == case["modes"] and several,
          f"{len(seen)} of {case['modes']} modes reached, at least three states in each: {several}")


def declared_dependencies(fmu):
    """Each output's and derivative's `dependencies` in the model structure, by value
    reference: a set, or None where the attribute is left out (every known)."""
    import xml.etree.ElementTree as ET
    import zipfile
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    declared = {}
    for element in root.find("ModelStructure"):
        if element.tag in ("Output", "ContinuousStateDerivative"):
            on = element.get("dependencies")
            declared[int(element.get("valueReference"))] = None if on is None else {int(v) for v in on.split()}
    return declared


def misuse(case):
    """Wrong calls: each returns the documented status, logs why, and the process lives."""
    description = read_model_description(case["fmu"])
    unzipped = extract(case["fmu"])
    by_name = {v.name: v for v in description.modelVariables}
    messages = []

    @ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
    def log(environment, status, category, message):
        messages.append((status, message.decode()))

    def fresh(kind="me"):
        fmu = FMU3Model(guid=description.guid, unzipDirectory=unzipped,
                        modelIdentifier=description.modelExchange.modelIdentifier, instanceName="misuse")
        dll = fmu.dll
        dll.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
        dll.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
        return fmu, dll

    def expect(name, status, want, needle):
        logged = [m for s, m in messages if needle in m]
        check("misuse: " + name, status == want and bool(logged),
              f"status {status} (want {want}); logged: {logged[-1] if logged else 'nothing'}")
        messages.clear()

    fmu, dll = fresh()
    token = description.guid.encode()
    bad = dll.fmi3InstantiateModelExchange(b"x", b"{not-the-token}", b"", False, False, None, log)
    expect("wrong instantiation token", 3 if not bad else 0, 3, "instantiation token")

    handle = ctypes.c_void_p(dll.fmi3InstantiateModelExchange(b"x", token, b"", False, False, None, log))
    values = (ctypes.c_double * 2)()
    vrs = (ctypes.c_uint32 * 2)(99999, 1)
    expect("unknown value reference", dll.fmi3GetFloat64(handle, vrs, 1, values, 1), 3, "99999")
    vrs[0] = by_name["Q"].valueReference
    expect("values fewer than value references", dll.fmi3GetFloat64(handle, vrs, 2, values, 1), 3,
           "value references but")
    ints = (ctypes.c_int32 * 1)()
    expect("a Float64 read as Int32", dll.fmi3GetInt32(handle, vrs, 1, ints, 1), 3, "Float64 variable")
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    status = dll.fmi3DoStep(handle, ctypes.c_double(0), ctypes.c_double(0.1), False,
                            ctypes.byref(flags[0]), ctypes.byref(flags[1]), ctypes.byref(flags[2]), ctypes.byref(last))
    expect("fmi3DoStep on a model-exchange instance", status, 3, "co-simulation function")
    one = (ctypes.c_uint32 * 1)(by_name["speed_ratio"].valueReference)
    value = (ctypes.c_double * 1)(1.0)
    expect("setting an output", dll.fmi3SetFloat64(handle, one, 1, value, 1), 3, "the FMU calculates it")
    one[0] = 0
    expect("setting the independent variable", dll.fmi3SetFloat64(handle, one, 1, value, 1), 3, "cannot set time")
    one[0] = by_name["Ip"].valueReference
    value[0] = float("nan")
    expect("a NaN parameter", dll.fmi3SetFloat64(handle, one, 1, value, 1), 3, "cannot be NaN")
    one[0] = by_name["solver.rtol"].valueReference
    value[0] = -1e-6
    expect("a negative tolerance", dll.fmi3SetFloat64(handle, one, 1, value, 1), 3, "must be positive")
    expect("fmi3ExitInitializationMode before entering it", dll.fmi3ExitInitializationMode(handle), 3,
           "not allowed in Instantiated")
    expect("fmi3EnterConfigurationMode (not provided)", dll.fmi3EnterConfigurationMode(handle), 3,
           "not provided")
    dll.fmi3FreeInstance(handle)
    dll.fmi3FreeInstance(handle)
    status = dll.fmi3EnterInitializationMode(handle, False, ctypes.c_double(0), ctypes.c_double(0), False,
                                             ctypes.c_double(0))
    check("misuse: freeing twice, then a call", status == 3,
          f"the second free returned, the call after it gave status {status}; the process lives")
    survivor = ctypes.c_void_p(dll.fmi3InstantiateModelExchange(b"y", token, b"", False, False, None, log))
    check("misuse: a new instance after all that", bool(survivor.value), "instantiated")
    dll.fmi3FreeInstance(survivor)


def fmu_states(case):
    """A co-simulation run from a saved FMU state, and from that state serialized and read
    back, retraces the run from where the state was taken, through the stator's unlocking,
    to the bit."""
    from fmpy.fmi3 import FMU3Slave
    description = read_model_description(case["fmu"])
    by_name = {v.name: v.valueReference for v in description.modelVariables}
    fmu = FMU3Slave(guid=description.guid, unzipDirectory=extract(case["fmu"]),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="states")
    fmu.instantiate()
    fmu.enterInitializationMode()
    fmu.setFloat64([by_name["pump_torque"], by_name["turbine_torque"]], [510.0, -500.0])
    fmu.exitInitializationMode()
    h, watched = 0.01, [by_name["omega_p"], by_name["omega_s"], by_name["Q"]]

    def run(t, steps):
        values = []
        for _ in range(steps):
            fmu.doStep(t, h)
            t += h
            values.append(fmu.getFloat64(watched))
        return t, values

    t, _ = run(0.0, 100)
    modes_before = fmu.getInt32([by_name["mode.22"]])
    state = fmu.getFMUState()
    t_end, ahead = run(t, 800)
    modes_after = fmu.getInt32([by_name["mode.22"]])
    fmu.setFMUState(state)
    _, again = run(t, 800)
    restored = fmu.deserializeFMUState(fmu.serializeFMUState(state))
    fmu.setFMUState(restored)
    _, third = run(t, 800)
    check("FMU state: saved and restored, then serialized and read back",
          ahead == again == third and modes_before != modes_after,
          f"800 steps from t = {t:.2f} to {t_end:.2f} s (the stator frees on the way: mode.22 "
          f"{modes_before[0]} -> {modes_after[0]}) retraced exactly, twice")
    fmu.freeFMUState(state)
    messages = []
    try:
        fmu.fmi3SetFMUState(fmu.component, restored)
        fmu.freeFMUState(restored)
        fmu.fmi3SetFMUState(fmu.component, restored)
        outcome = "accepted"
    except Exception as e:
        outcome = str(e)
    check("FMU state: a freed state is refused", "status 3" in outcome, outcome)
    try:
        fmu.deserializeFMUState(b"GSFMUST1" + b"\x00" * 40)
        outcome = "accepted"
    except Exception as e:
        outcome = str(e)
    check("FMU state: bytes that are not a state are refused", "status 3" in outcome, outcome)
    fmu.terminate()
    fmu.freeInstance()


def readme_example(case):
    """The README's FMPy example, run on the paper-forward FMU."""
    import contextlib
    import io
    import re
    with open(case["readme"]) as f:
        readme = f.read()
    code = re.search(r"```python\n(.*?)```", readme, re.S).group(1).replace('"tc.fmu"', repr(case["fmu"]))
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(code, {})
    coupling = float(printed.getvalue().split()[0])
    check("the README's FMPy example", relative(coupling, case["unlock_time"]) < 1e-3,
          f"prints {coupling:.4f} s, graphsim's coupling point is {case['unlock_time']:.4f} s")


def main():
    with open(sys.argv[1]) as f:
        references = json.load(f)
    validation(references["fmus"])
    structured(references["structured"])
    paper_forward(references["paper_forward"])
    engine_braking(references["engine_braking"])
    for case in references["grids"]:
        grid(case)
    jacobians(references["jacobians"])
    misuse(references["misuse"])
    fmu_states(references["misuse"])
    readme_example(references["readme"])
    print(f"{len(FAILURES)} failed" if FAILURES else "all FMPy checks passed")
    sys.exit(1 if FAILURES else 0)


if __name__ == "__main__":
    main()
