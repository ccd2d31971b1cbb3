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
        ("tree that cannot be normal", Ok(format!("{}\n[[edge]]\nid = \"w1\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"1\"\n\n[[edge]]\nid = \"w2\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"2\"\n", fig2())), check(), 2, "across drivers w1, w2 form a loop"),
        ("structurally singular mode", Ok(format!("{}\n[[edge]]\nid = \"w\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"F\"\n", fig2()).replacen("initial = { omega = 0, tau_k = 0 }", "initial = { tau_k = 0 }", 1)), equations(), 2, "structurally singular"),
        ("unknown scenario", Err("torque_converter"), run("nope"), 2, "has no scenario `nope`; its scenarios are: paper-forward, engine-braking"),
        ("zero tolerance in the scenario", Ok(replaced("rtol = 1e-8", "rtol = 0.0")), run("step"), 2, "solver rtol = 0 must be a positive number"),
        ("zero tolerance flag", Err("torque_converter"), vec!["@simulate", "--scenario", "paper-forward", "--atol=0"], 2, "--atol 0 must be a positive number"),
        ("end before start", Ok(replaced("stop = { t_end = 10 }", "t_start = 2\nstop = { t_end = 1 }")), run("step"), 2, "ends at t = 1 which is not after its start t = 2"),
        ("initial state missing a state", Ok(replaced("initial = { omega = 0, tau_k = 0 }", "initial = { omega = 0 }")), run("step"), 2, "gives no initial value for state tau_k"),
        ("initial state with NaN", Ok(replaced("initial = { omega = 0, tau_k = 0 }", "initial = { omega = nan, tau_k = 0 }")), run("step"), 2, "the initial value of `omega` is not a finite number"),
        ("input that blows up", Ok(replaced("inputs = { F = { step = { before = 0, after = 1, at = 0.1 } } }", "inputs = { F = { expr = \"exp(exp(exp(t)))\" } }")), run("step"), 3, "in mode default, state"),
        ("too many steps", Ok(replaced("rtol = 1e-8", "rtol = 1e-8, max_steps = 20")), run("step"), 3, "more than 20 steps were needed; stopped at t ="),
    ]
}

#[test]
fn every_bad_input_gets_its_message_and_exit_code() {
    let dir = common::scratch("errors");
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
