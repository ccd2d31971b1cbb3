//! Every kind of bad input and the message it gets: one row per kind, the same rows as
//! the README's table. Each must exit with the documented code, name the place, and
//! never panic.

mod common;

use common::{graphsim, root};

fn fig2() -> String {
    std::fs::read_to_string(root().join("models/rotational_msd.toml")).unwrap()
}

fn replaced(from: &str, to: &str) -> String {
    let text = fig2();
    assert!(text.contains(from), "`{from}` not in the Fig. 2 model");
    text.replacen(from, to, 1)
}

/// (row, model text or a built-in model's name, arguments after the model, exit code, message part)
type Row = (
    &'static str,
    Result<String, &'static str>,
    Vec<&'static str>,
    i32,
    &'static str,
);

fn rows() -> Vec<Row> {
    let check = || vec![];
    let equations = || vec!["@equations"];
    let run = |scenario: &'static str| vec!["@simulate", "--scenario", scenario];
    vec![
        ("empty file", Ok(String::new()), check(), 2, "the model file is empty"),
        ("not TOML", Ok("\u{1}\u{2} this is not [ toml".to_owned()), check(), 2, "error[toml]"),
        ("truncated file", Ok(fig2()[..fig2().find("[[edge]]\nid = \"I3\"").unwrap() + 12].to_owned()), check(), 2, "error[toml]"),
        ("wrong type", Ok(replaced("value = 0.5", "value = \"big\"")), check(), 2, "invalid type: string \"big\", expected f64"),
        ("unknown edge type", Ok(replaced("type = \"damper\"", "type = \"dampr\"")), check(), 2, "is not an edge type; did you mean `damper`"),
        ("unknown domain", Ok(replaced("a = { domain = \"rotational\"", "a = { domain = \"rotatonal\"")), check(), 2, "which is not known; did you mean `rotational`"),
        ("missing id", Ok(replaced("id = \"c4\"\n", "")), check(), 2, "missing field `id`"),
        ("duplicate id", Ok(replaced("id = \"c4\"", "id = \"k1\"")), check(), 2, "edge id `k1` is used twice"),
        ("dangling node", Ok(replaced("a = { domain", "b = \"rotational\"\na = { domain")), check(), 2, "node `b` is declared but no edge touches it"),
        ("edge across domains", Ok(replaced("a = { domain", "h = \"hydraulic\"\nx = \"hydraulic\"\na = { domain").replacen("from = \"a\"\nto = \"g\"\nvalue = \"c\"", "from = \"h\"\nto = \"g\"\nvalue = \"c\"", 1)), check(), 2, "an edge belongs to one domain"),
        ("transducer with a missing edge", Ok(format!("{}\n[[transducer]]\nid = \"gear\"\ntype = \"transformer\"\nedges = [\"k1\", \"nope\"]\nvalue = \"2\"\n", fig2())), check(), 2, "names edge nope, which does not exist"),
        ("expression syntax error", Ok(replaced("value = \"c\"", "value = \"c*(\"")), check(), 2, "edge c4 value: `c*(`: expected a number, a name or `(`"),
        ("unknown symbol", Ok(replaced("value = \"c\"", "value = \"c*zeta\"")), check(), 2, "uses `zeta`, which is not a parameter"),
        ("division by a zero parameter", Ok(replaced("c = { value = 0.8", "c = { value = 0.0").replacen("value = \"k\"", "value = \"k/c\"", 1)), check(), 2, "divides by parameter `c`, which is 0"),
        ("unit that is not one, strict", Ok(replaced("unit = \"N*m/rad\"", "unit = \"N*m/furlong\"")), vec!["--strict-units"], 2, "error[unknown-unit]: parameter `k` has the unit `N*m/furlong`: `furlong` is not a unit"),
        ("dimension mismatch, strict", Ok(replaced("unit = \"kg*m^2\"", "unit = \"kg\"")), vec!["--strict-units"], 2, "edge I3's value `I` is in kg, but an edge of type `inertia` in the rotational domain"),
        ("tree that cannot be normal", Ok(format!("{}\n[[edge]]\nid = \"w1\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"1\"\n\n[[edge]]\nid = \"w2\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"2\"\n", fig2())), check(), 2, "across drivers w1, w2 form a loop"),
        ("structurally singular mode", Ok(format!("{}\n[[edge]]\nid = \"w\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"F\"\n", fig2()).replacen("initial = { omega = 0, tau_k = 0 }", "initial = { tau_k = 0 }", 1)), equations(), 2, "structurally singular"),
        ("unknown scenario", Err("torque_converter"), run("nope"), 2, "has no scenario `nope`; its scenarios are: paper-forward, engine-braking"),
        ("zero tolerance in the scenario", Ok(replaced("rtol = 1e-8", "rtol = 0.0")), run("step"), 2, "solver rtol = 0 must be a positive number"),
        ("zero tolerance flag", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--atol=0"], 2, "--atol 0 must be a positive number"),
        ("misspelt parameter flag", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--param", "Spp=0.00033"], 2, "--param Spp: the model has no parameter `Spp`; it has"),
        ("parameter flag that is not a number", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--param", "Sp=wide"], 2, "--param `Sp=wide` must be NAME=VALUE with a finite number"),
        ("misspelt initial state flag", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--initial", "omega_pp=300"], 2, "--initial omega_pp: the model has no state of the initial mode `omega_pp`; it has omega_p, omega_t, Q; did you mean `omega_p`?"),
        ("misspelt input flag", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--input", "pump_torqe=400"], 2, "did you mean `pump_torque`?"),
        ("input table file that is not there", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--input", "pump_torque=nowhere.csv"], 2, "--input pump_torque: cannot read nowhere.csv"),
        ("end time before the start", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--t-end=-1"], 2, "--t-end -1 must be a finite time after the scenario's start, t = 0"),
        ("end before start", Ok(replaced("stop = { t_end = 10 }", "t_start = 2\nstop = { t_end = 1 }")), run("step"), 2, "ends at t = 1 which is not after its start t = 2"),
        ("initial state missing a state", Ok(replaced("initial = { omega = 0, tau_k = 0 }", "initial = { omega = 0 }")), run("step"), 2, "gives no initial value for state tau_k"),
        ("initial state with NaN", Ok(replaced("initial = { omega = 0, tau_k = 0 }", "initial = { omega = nan, tau_k = 0 }")), run("step"), 2, "the initial value of `omega` is not a finite number"),
        ("input that blows up", Ok(replaced("inputs = { F = { step = { before = 0, after = 1, at = 0.1 } } }", "inputs = { F = { expr = \"exp(exp(exp(t)))\" } }")), run("step"), 3, "in mode default, state"),
        ("too many steps", Ok(replaced("rtol = 1e-8", "rtol = 1e-8, max_steps = 20")), run("step"), 3, "more than 20 steps were needed; stopped at t ="),
        // Beyond what a model or a flag may ask for: refused before the work starts.
        ("expression nested 100,000 deep", Ok(replaced("value = \"c\"", &format!("value = \"{}c{}\"", "(".repeat(100_000), ")".repeat(100_000)))), check(), 2, "the expression is nested more than 200 deep"),
        ("number out of range", Ok(replaced("value = \"c\"", "value = \"c*1e999\"")), check(), 2, "`1e999` is out of the range of numbers graphsim computes with"),
        ("number too small to read", Ok(replaced("value = \"c\"", "value = \"c*1e-2147483648\"")), equations(), 2, "`1e-2147483648` has the decimal exponent -2147483648, beyond the ±400 graphsim reads (MAX_DECIMAL_EXPONENT"),
        ("huge exponent", Ok(replaced("value = \"c\"", "value = \"c*omega^1000\"")), check(), 2, "the exponent 1000 is larger than 100"),
        ("switches multiplying into too many modes", Ok(format!("{}{}", fig2(), (0..11).map(|i| format!("\n[[switch]]\nname = \"s{i}\"\ncondition = \"omega\"\nmodes = [\"up\", \"down\"]\n")).collect::<String>())), check(), 2, "the number of modes is 2048, more than the limit of 256"),
        ("modes times expressions past their bound", Ok(format!("{}{}", fig2(), (0..6).map(|i| format!("\n[[switch]]\nname = \"s{i}\"\ncondition = \"omega\"\nmodes = [\"up\", \"down\"]\n")).collect::<String>())), vec!["--limit", "derived_bytes=1000"], 2, "the text derived over the model's 64 modes (its expressions' bytes times the modes) is"),
        ("model name with a path in it", Ok(replaced("name = \"rotational_msd\"", "name = \"../../x\"")), check(), 2, "the model's name `../../x` can only have letters, digits, `_` and `-`"),
        ("parameter named self", Ok(replaced("c = { value = 0.8", "self = { value = 1.0 }\nc = { value = 0.8").replacen("value = \"c\"", "value = \"c*self\"", 1)), check(), 2, "`self` cannot name a parameter"),
        ("division by an expression that is 0", Ok(replaced("value = \"c\"", "value = \"c/(k-20)\"")), equations(), 2, "divides by `-20 + k`, which is 0 with the model's parameters"),
        ("log of a negative number", Ok(replaced("value = \"c\"", "value = \"c*log(k - 21)\"")), equations(), 2, "takes the log of `-21 + k`, which is -1 with the model's parameters"),
        ("square root of a negative number", Ok(replaced("value = \"c\"", "value = \"c + sqrt(k - 21)\"")), equations(), 2, "takes a fractional power (1/2) of `-21 + k`, which is -1"),
        ("coefficients that expand without end", Ok(format!("{}\n[coefficients]\nc0 = {{ value = \"omega\" }}\n{}", replaced("value = \"c\"", "value = \"c*c30\""), (1..=30).map(|i| format!("c{i} = {{ value = \"c{j}*c{j} + c{j}\" }}\n", j = i - 1)).collect::<String>())), equations(), 2, "written out with its coefficients it is more than 16777216 bytes"),
        ("file too large", Ok(fig2()), vec!["--limit", "file_bytes=100"], 2, "its size in bytes is"),
        ("algebraic loop past its bound", Ok(include_str!("../../../graphsim-symbolic/tests/models/damper_loop.toml").to_owned()), vec!["@equations", "--limit", "equation_bytes=2000"], 2, "more than the limit of 2000 (raise it with --limit equation_bytes=N"),
        ("output past its bound", Ok(replaced("[outputs]\n", &format!("[outputs]\nbig = {{ value = \"{}\", unit = \"1\" }}\n", (1..40).map(|i| format!("omega^{i}")).collect::<Vec<_>>().join(" + ")))), vec!["@equations", "--limit", "equation_bytes=100"], 2, "the size in bytes of an output or guard written in the states is 274, more than the limit of 100"),
        ("sensitivities of more states than a dense solve takes", Err("rotational_msd"), vec!["@sensitivity", "--scenario", "step", "--params", "c", "--limit", "dense_states=1"], 2, "the sensitivity equations take densely at every evaluation (in the largest mode) is 2, more than the limit of 1"),
        ("generated code past its bound", Err("rotational_msd"), vec!["@generate", "--out", "never.rs", "--limit", "generated_instructions=5"], 2, "the generated code's tape instructions (in 1 mode) is 34, more than the limit of 5"),
        ("model too large", Ok(fig2()), vec!["--limit", "edges=3"], 2, "the number of edges (includes joined) is 5, more than the limit of 3"),
        ("unknown limit", Err("rotational_msd"), vec!["--limit", "nonsense=3"], 2, "`nonsense` is not a limit; the limits are file_bytes"),
        ("output grid too fine", Err("rotational_msd"), vec!["@simulate", "--scenario", "step", "--output-step", "1e-300"], 2, "--output-step 1e-300 gives 1.000e301 grid points"),
        ("scenario asking for too many steps", Ok(replaced("rtol = 1e-8", "rtol = 1e-8, max_steps = 10000000000")), run("step"), 2, "the steps a run may take (max_steps) is 10000000000, more than the limit of 1000000000"),
        ("too many repeats", Err("rotational_msd"), vec!["@simulate", "--scenario", "step", "--repeat", "100000000000"], 2, "--repeat is 100000000000, more than the limit of 1000000"),
        ("characteristic of too many points", Err("torque_converter"), vec!["@characteristic", "--ratios", "0:1:1000000000"], 2, "number of points is 1000000000, more than the limit of 100000"),
        ("family of too many stages", Err("rc-ladder"), vec!["@family", "--stages", "100000000"], 2, "--stages is 100000000, more than the limit of 100000"),
        ("sweep of too many runs", Err("torque_converter"), vec!["@sweep", "--scenario", "paper-forward", "--param", "Rp=0.1:0.2:100000", "--param", "It=0.8:1.0:100000"], 2, "the sweep's number of runs (the product of its --param steps) is 10000000000"),
        ("too many threads", Err("torque_converter"), vec!["@sweep", "--scenario", "paper-forward", "--param", "Rp=0.1:0.2:2", "--jobs", "100000"], 2, "--jobs is 100000, more than the limit of 1024"),
        ("sweep whose every run fails", Ok(replaced("rtol = 1e-8", "rtol = 1e-8, max_steps = 20")), vec!["@sweep", "--scenario", "step", "--param", "c=0.5:0.8:3", "--out", "/dev/null"], 3, "every run of the sweep failed"),
        ("FMU of an unknown scenario", Err("torque_converter"), vec!["@fmu", "--scenario", "nope", "-o", "never.fmu"], 2, "has no scenario `nope`; its scenarios are: paper-forward, engine-braking"),
        ("FMU baking inputs without a scenario", Err("rotational_msd"), vec!["@fmu", "--bake-inputs", "-o", "never.fmu"], 2, "baking inputs in needs a scenario (--scenario)"),
        ("component with an unknown parameter", Ok(stages("parameters = { kk = 3 }\n")), vec![], 2, "component `one`: it has no parameter `kk` (its parameters: I, k, c)"),
        ("component with a port left unbound", Ok(stages("").replace(", left = \"g\"", "")), vec![], 2, "component `one`: port `left` of `one` is not connected"),
        ("component bound to a node of another domain", Ok(stages("").replace("left = \"g\"", "left = \"h\"").replace("[[component]]", "h = \"hydraulic\"\n[[component]]")), vec![], 2, "`nodes` joins `one.left` (rotational domain) to `h` (hydraulic domain)"),
        ("component array index out of range", Ok(stages("count = 2\n").replace("left = \"g\"", "left = \"one[i-1].disk\"")), vec![], 2, "`[i-1]` is 0: instances are numbered from 1"),
        ("component file outside the folder", Ok(stages("").replace("file = \"disk_stage.toml\"", "file = \"../disk_stage.toml\"")), vec![], 2, "component file `../disk_stage.toml` must be a path inside the model's folder"),
        ("component that instantiates itself", Ok(stages("").replace("disk_stage.toml", "loop.toml")), vec![], 2, "`loop.toml` instantiates itself"),
        ("component node bound twice", Ok(stages("").replace("left = \"g\" }", "left = \"g\", ground = \"g\" }")), vec![], 2, "duplicate key"),
        ("error inside an instance", Ok(stages("").replace("left = \"g\" }", "left = \"g\", disk = \"g\" }")), vec![], 2, "disk_stage.toml:22:1)\n   |\n22 | [[edge]]"),
    ]
}

/// A model of one instance of `disk_stage.toml` (which the test puts beside the rows),
/// `extra` added to its `[[component]]` table.
fn stages(extra: &str) -> String {
    format!(
        "[model]\nname = \"parent\"\n[inputs]\nT = {{ unit = \"N*m\" }}\n[nodes]\n\
         g = {{ domain = \"rotational\", datum = true }}\n[[component]]\nname = \"one\"\n\
         file = \"disk_stage.toml\"\n{extra}inputs = {{ tau = \"T\" }}\nnodes = {{ ground = \"g\", left = \"g\" }}\n"
    )
}

#[test]
fn every_bad_input_gets_its_message_and_exit_code() {
    let dir = common::scratch("errors");
    // The component files the component rows use, beside them.
    std::fs::copy(
        root().join("models/components/disk_stage.toml"),
        dir.join("disk_stage.toml"),
    )
    .unwrap();
    let looping =
        "[model]\nname = \"loop\"\n[[component]]\nname = \"again\"\nfile = \"loop.toml\"\n";
    std::fs::write(dir.join("loop.toml"), looping).unwrap();
    for (k, (row, model, args, code, wanted)) in rows().into_iter().enumerate() {
        let model_arg = match &model {
            Ok(text) => {
                let path = dir.join(format!("row{k}.toml"));
                std::fs::write(&path, text).unwrap();
                path.display().to_string()
            }
            Err(builtin) => (*builtin).to_owned(),
        };
        let (command, rest) = match args.first() {
            Some(c) if c.starts_with('@') => (&c[1..], &args[1..]),
            _ => ("check", &args[..]),
        };
        let out = graphsim()
            .arg(command)
            .arg(&model_arg)
            .args(rest)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(code),
            "{row}: exit code; stderr:\n{stderr}"
        );
        assert!(
            stderr.contains(wanted),
            "{row}: `{wanted}` missing from:\n{stderr}"
        );
        assert!(
            !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
            "{row}: {stderr}"
        );
        if model.is_ok() && command == "check" {
            assert!(
                stderr.contains(&format!("{model_arg}:")),
                "{row}: names the file:\n{stderr}"
            );
        }
    }
}

/// The README's table and these rows are one list: the same cases, in the same order,
/// with the same exit codes.
#[test]
fn the_readme_table_lists_every_row() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let table: Vec<(String, i32)> = readme
        .lines()
        .skip_while(|l| !l.starts_with("| bad input | command | exit |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            (cells[1].to_owned(), cells[3].parse().unwrap())
        })
        .collect();
    let rows: Vec<(String, i32)> = rows()
        .into_iter()
        .map(|(row, _, _, code, _)| (row.to_owned(), code))
        .collect();
    assert_eq!(table, rows);
}

/// A panic inside the symbolica worker (injected, as a bug would cause one) reaches the
/// user as a typed internal error naming the mode being derived, exit 3, with no panic
/// message or backtrace note, unless `RUST_BACKTRACE` asks for them.
#[test]
fn a_panic_in_the_worker_is_an_internal_error_naming_the_mode() {
    // Not the shipped text, so that `simulate` derives it rather than run generated code.
    let dir = common::scratch("worker-panic");
    let file = dir.join("fig2.toml");
    std::fs::write(&file, replaced("value = 0.5", "value = 0.6")).unwrap();
    for command in [
        vec!["equations", "rotational_msd"],
        vec!["simulate", file.to_str().unwrap(), "--scenario", "step"],
    ] {
        let out = graphsim()
            .args(&command)
            .env("GRAPHSIM_INJECT_PANIC", "derive")
            .env_remove("RUST_BACKTRACE")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{command:?}: {stderr}");
        assert!(
            stderr.contains(
                "internal error while deriving mode default of model `rotational_msd`: a panic injected"
            ),
            "{command:?}: {stderr}"
        );
        assert!(
            !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
            "{command:?}: {stderr}"
        );
    }
    let asked = graphsim()
        .args(["equations", "rotational_msd"])
        .env("GRAPHSIM_INJECT_PANIC", "derive")
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&asked.stderr);
    assert_eq!(asked.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("panicked") && stderr.contains("stack backtrace"),
        "{stderr}"
    );
}
