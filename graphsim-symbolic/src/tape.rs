//! From symbolica's optimizing evaluator to graphsim's symbolica-free [`Tape`].

use graphsim_core::equations::{Function, Instruction, Op, Slot, Tape};
use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::{Instruction as SymInstruction, OptimizationSettings, Slot as SymSlot};

fn slot(s: &SymSlot) -> Slot {
    match *s {
        SymSlot::Param(i) => Slot::Input(i),
        SymSlot::Const(i) => Slot::Constant(i),
        SymSlot::Temp(i) => Slot::Temp(i),
        SymSlot::Out(i) => Slot::Output(i),
    }
}

pub(crate) fn function(name: &str) -> Result<Function, String> {
    Ok(match name {
        "sin" => Function::Sin,
        "cos" => Function::Cos,
        "tan" => Function::Tan,
        "sec" => Function::Sec,
        "exp" => Function::Exp,
        "log" => Function::Log,
        "sqrt" => Function::Sqrt,
        "abs" | "gs_abs" => Function::Abs,
        "gs_sign" => Function::Sign,
        other => {
            return Err(format!(
                "the derived equations call `{other}`, which graphsim cannot evaluate"
            ));
        }
    })
}

/// Beyond this many variables (time, states, rates, inputs, parameters) no Horner
/// schemes are searched for.
const HORNER_VARIABLES: usize = 100;

/// Builds one tape computing `exprs` from `params` (in that order), with symbolica's
/// common-subexpression elimination and Horner schemes, and checks it against
/// symbolica's own evaluation at `probe` (inputs) before handing it over.
pub fn build(exprs: &[Atom], params: &[Atom], probe: &[f64]) -> Result<Tape, String> {
    if exprs.is_empty() {
        return Ok(Tape {
            inputs: params.len(),
            ..Tape::default()
        });
    }
    // Horner schemes pay off where a few variables are shared by many terms (a
    // torque converter's four states); their search grows with variables times
    // expressions, which is quadratic in a large model whose expressions each read a
    // few neighbours. There, common subexpressions are still shared.
    let settings = if params.len() > HORNER_VARIABLES {
        OptimizationSettings::default().horner_iterations(0)
    } else {
        OptimizationSettings::default()
    };
    let evaluator = Atom::evaluator_multiple(exprs, params)
        .optimization_settings(settings)
        .build()
        .map_err(|e| format!("cannot build an evaluator for the derived equations: {e}"))?;
    let mut evaluator = evaluator.map_coeff(&|c| c.re.to_f64());
    let exported = evaluator.export_instructions();
    if !exported.sub_evaluators.is_empty() {
        return Err(
            "the derived equations need nested evaluators, which graphsim does not translate"
                .to_owned(),
        );
    }
    let mut instructions = Vec::with_capacity(exported.instructions.len());
    for i in &exported.instructions {
        let (target, op) = match i {
            SymInstruction::Add(out, args, _) => {
                (slot(out), Op::Add(args.iter().map(slot).collect()))
            }
            SymInstruction::Mul(out, args, _) => {
                (slot(out), Op::Mul(args.iter().map(slot).collect()))
            }
            SymInstruction::Pow(out, base, n, _) => (slot(out), Op::Powi(slot(base), *n)),
            SymInstruction::Powf(out, base, exponent, _) => {
                (slot(out), Op::Powf(slot(base), slot(exponent)))
            }
            SymInstruction::Fun(out, call, _) => {
                let (symbol, _tags, args) = &**call;
                if args.len() != 1 {
                    return Err(format!(
                        "`{}` is called with {} arguments",
                        symbol.get_stripped_name(),
                        args.len()
                    ));
                }
                (
                    slot(out),
                    Op::Call(function(symbol.get_stripped_name())?, slot(&args[0])),
                )
            }
            SymInstruction::Assign(out, source) => (slot(out), Op::Copy(slot(source))),
            other => {
                return Err(format!(
                    "the evaluator produced control flow ({other:?}), which graphsim does not translate"
                ));
            }
        };
        instructions.push(Instruction { target, op });
    }
    // Symbolica's count can include temporaries no instruction uses (four outputs and no
    // temporary reported as five): the tape holds the ones it writes.
    let temps = instructions
        .iter()
        .filter_map(|i| match i.target {
            Slot::Temp(k) => Some(k + 1),
            _ => None,
        })
        .max()
        .unwrap_or(0)
        .min(exported.temporary_count);
    let tape = Tape {
        inputs: exported.input_count,
        outputs: exported.output_count,
        temps,
        constants: exported.constants.clone(),
        instructions,
    };
    // The translation must compute what symbolica computes.
    let mut expected = vec![0.0; exported.output_count];
    evaluator.evaluate(probe, &mut expected);
    let got = tape.evaluate_alloc(probe);
    for (k, (a, b)) in got.iter().zip(&expected).enumerate() {
        let scale = a.abs().max(b.abs()).max(1.0);
        // Equal infinities (a division by zero at the probe point) agree too: the
        // numeric checks say what is wrong with such a model, not this one.
        if !(a == b || (a - b).abs() <= 1e-12 * scale || (a.is_nan() && b.is_nan())) {
            return Err(format!(
                "internal error: the translated tape gives {a} for output {k} where symbolica's evaluator gives {b}"
            ));
        }
    }
    Ok(tape)
}
