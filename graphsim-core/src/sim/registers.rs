//! A tape turned into the interpreter's own form: every slot an index into one register
//! file (the tape's inputs, then its constants, temporaries and outputs), and the
//! commonest operations, sums and products of two, as instructions of their own.
//!
//! The tape as derived ([`Tape`]) is the form the derivation checks and code generation
//! read; reading a slot there means matching on its kind and an add means following a
//! vector of operands. Here each read is one indexed load, so an interpreted right-hand
//! side costs a few loads and one branch per operation. The arithmetic and its order are
//! the tape's, so both give the same bits.
//!
//! The operations that read only constants and the parameters are split off and run once
//! per parameter set ([`RegisterTape::prepare`]), as generated code hoists them: each such
//! result gets a register of its own, since the tape reuses its temporaries and outputs.

use crate::equations::{Function, Op, Slot, Tape, powi};

#[cfg(feature = "jit")]
pub mod compiled;

/// One operation, its operands as register indices.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Step {
    Add2 {
        target: u32,
        a: u32,
        b: u32,
    },
    Mul2 {
        target: u32,
        a: u32,
        b: u32,
    },
    /// The sum of `operands[start..start + len]`, in order.
    Sum {
        target: u32,
        start: u32,
        len: u32,
    },
    Product {
        target: u32,
        start: u32,
        len: u32,
    },
    Powi {
        target: u32,
        base: u32,
        n: i64,
    },
    Powf {
        target: u32,
        base: u32,
        exponent: u32,
    },
    Call {
        target: u32,
        function: Function,
        argument: u32,
    },
    Copy {
        target: u32,
        source: u32,
    },
}

/// A tape over one register file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RegisterTape {
    /// The operations of the parameters alone, for [`RegisterTape::prepare`].
    prepared: Vec<Step>,
    /// The rest, for every call.
    steps: Vec<Step>,
    /// The operands of sums and products of more than two.
    operands: Vec<u32>,
    inputs: usize,
    outputs_start: usize,
    outputs: usize,
}

/// A tape too large for 32-bit register indices (billions of slots: no model fits).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TooManyRegisters;

impl RegisterTape {
    /// The tape in register form, and a register file for it with the constants in
    /// place; its inputs `fixed` (the parameters) stay the same from one call to the
    /// next until [`RegisterTape::prepare`] is run again.
    pub(crate) fn new(
        tape: &Tape,
        fixed: std::ops::Range<usize>,
    ) -> Result<(RegisterTape, Vec<f64>), TooManyRegisters> {
        let constants_start = tape.inputs;
        let temps_start = constants_start + tape.constants.len();
        let outputs_start = temps_start + tape.temps;
        let tape_registers = outputs_start + tape.outputs;
        // At most one more register per operation, for the hoisted ones.
        let most = tape_registers + tape.instructions.len();
        u32::try_from(most).map_err(|_| TooManyRegisters)?;
        // Every index is below `most`, which fits in u32.
        let register = |slot: Slot| -> usize {
            match slot {
                Slot::Input(i) => i,
                Slot::Constant(i) => constants_start + i,
                Slot::Temp(i) => temps_start + i,
                Slot::Output(i) => outputs_start + i,
            }
        };
        // Where each register's current value is, and which registers hold values of
        // the parameters alone.
        let mut current: Vec<u32> = (0..tape_registers as u32).collect();
        let mut is_fixed = vec![false; tape_registers];
        is_fixed[constants_start..temps_start].fill(true);
        let fixed_end = fixed.end.min(tape.inputs);
        is_fixed[fixed.start.min(fixed_end)..fixed_end].fill(true);
        let mut operands = Vec::new();
        let (mut prepared, mut steps) = (Vec::new(), Vec::with_capacity(tape.instructions.len()));
        for instruction in &tape.instructions {
            let reads = instruction_reads(&instruction.op);
            let hoisted = reads
                .iter()
                .all(|&s| is_fixed[current[register(s)] as usize]);
            let original = register(instruction.target);
            let target = if hoisted {
                is_fixed.push(true);
                (is_fixed.len() - 1) as u32
            } else {
                is_fixed[original] = false;
                original as u32
            };
            let step = lowered(
                &instruction.op,
                target,
                |slot| current[register(slot)],
                &mut operands,
            );
            current[original] = target;
            if hoisted {
                prepared.push(step);
            } else {
                steps.push(step);
            }
        }
        // An output whose last value was hoisted is copied into place at every call (the
        // calls may use it as scratch before).
        for (output, &value) in current.iter().enumerate().skip(outputs_start) {
            if value as usize != output {
                steps.push(Step::Copy {
                    target: output as u32,
                    source: value,
                });
            }
        }
        let mut registers = vec![0.0; is_fixed.len()];
        registers[constants_start..temps_start].copy_from_slice(&tape.constants);
        let tape = RegisterTape {
            prepared,
            steps,
            operands,
            inputs: tape.inputs,
            outputs_start,
            outputs: tape.outputs,
        };
        Ok((tape, registers))
    }

    /// The tape's inputs in a register file.
    pub(crate) fn inputs<'r>(&self, registers: &'r mut [f64]) -> &'r mut [f64] {
        &mut registers[..self.inputs]
    }

    /// The tape's outputs in a register file.
    pub(crate) fn outputs<'r>(&self, registers: &'r [f64]) -> &'r [f64] {
        &registers[self.outputs_start..self.outputs_start + self.outputs]
    }

    /// Computes what depends on the parameters alone, in a register file whose inputs
    /// are set: once per parameter set, before [`RegisterTape::evaluate`].
    pub(crate) fn prepare(&self, registers: &mut [f64]) {
        self.run(&self.prepared, registers);
    }

    /// Runs the tape over its register file (from [`RegisterTape::new`]) whose inputs
    /// are set and that is prepared for the parameters among them.
    pub(crate) fn evaluate(&self, registers: &mut [f64]) {
        self.run(&self.steps, registers);
    }

    fn run(&self, steps: &[Step], r: &mut [f64]) {
        let at = |i: u32| i as usize;
        for step in steps {
            match *step {
                Step::Add2 { target, a, b } => r[at(target)] = r[at(a)] + r[at(b)],
                Step::Mul2 { target, a, b } => r[at(target)] = r[at(a)] * r[at(b)],
                Step::Sum { target, start, len } => {
                    let operands = &self.operands[at(start)..at(start) + at(len)];
                    r[at(target)] = operands.iter().map(|&k| r[at(k)]).sum();
                }
                Step::Product { target, start, len } => {
                    let operands = &self.operands[at(start)..at(start) + at(len)];
                    r[at(target)] = operands.iter().map(|&k| r[at(k)]).product();
                }
                Step::Powi { target, base, n } => r[at(target)] = powi(r[at(base)], n),
                Step::Powf {
                    target,
                    base,
                    exponent,
                } => r[at(target)] = r[at(base)].powf(r[at(exponent)]),
                Step::Call {
                    target,
                    function,
                    argument,
                } => r[at(target)] = function.apply(r[at(argument)]),
                Step::Copy { target, source } => r[at(target)] = r[at(source)],
            }
        }
    }
}

/// One operation as a step writing `target`, its operands' registers from `read`, the
/// operands of long sums and products appended to `operands`.
fn lowered(op: &Op, target: u32, read: impl Fn(Slot) -> u32, operands: &mut Vec<u32>) -> Step {
    let mut span = |args: &[Slot]| -> (u32, u32) {
        let start = operands.len() as u32;
        operands.extend(args.iter().map(|&s| read(s)));
        (start, args.len() as u32)
    };
    match op {
        Op::Add(args) if args.len() == 2 => Step::Add2 {
            target,
            a: read(args[0]),
            b: read(args[1]),
        },
        Op::Mul(args) if args.len() == 2 => Step::Mul2 {
            target,
            a: read(args[0]),
            b: read(args[1]),
        },
        Op::Add(args) => {
            let (start, len) = span(args);
            Step::Sum { target, start, len }
        }
        Op::Mul(args) => {
            let (start, len) = span(args);
            Step::Product { target, start, len }
        }
        &Op::Powi(base, n) => Step::Powi {
            target,
            base: read(base),
            n,
        },
        &Op::Powf(base, exponent) => Step::Powf {
            target,
            base: read(base),
            exponent: read(exponent),
        },
        &Op::Call(function, argument) => Step::Call {
            target,
            function,
            argument: read(argument),
        },
        &Op::Copy(source) => Step::Copy {
            target,
            source: read(source),
        },
    }
}

/// The slots an operation reads.
fn instruction_reads(op: &Op) -> Vec<Slot> {
    match op {
        Op::Add(args) | Op::Mul(args) => args.clone(),
        &Op::Powf(base, exponent) => vec![base, exponent],
        &Op::Powi(x, _) | &Op::Call(_, x) | &Op::Copy(x) => vec![x],
    }
}

#[cfg(test)]
mod tests {
    use super::RegisterTape;
    use crate::equations::{Function, Instruction, Op, Slot, Tape};

    /// The register program against the tape's own evaluation, bit for bit, with each
    /// choice of fixed inputs.
    /// Every kind of operation, outputs used as scratch before their final value, a
    /// temporary of the parameters alone overwritten and read again.
    fn every_kind_of_operation() -> Tape {
        use Slot::{Constant as C, Input as I, Output as O, Temp as T};
        let instruction = |target, op| Instruction { target, op };
        Tape {
            inputs: 3,
            outputs: 3,
            temps: 3,
            constants: vec![0.1, -2.5, 3.0],
            instructions: vec![
                // Of the constants and I(2) alone.
                instruction(T(2), Op::Mul(vec![I(2), C(2)])),
                instruction(O(2), Op::Call(Function::Cos, T(2))),
                instruction(T(0), Op::Add(vec![I(0), C(0)])),
                instruction(T(1), Op::Mul(vec![I(1), T(0)])),
                instruction(O(1), Op::Add(vec![T(0), T(1), I(2), C(1)])),
                instruction(T(0), Op::Add(vec![T(2), C(0)])),
                instruction(T(2), Op::Mul(vec![O(1), C(2), I(0)])),
                instruction(T(1), Op::Powf(I(1), C(2))),
                instruction(O(0), Op::Call(Function::Sin, T(1))),
                instruction(T(2), Op::Copy(O(0))),
                instruction(O(1), Op::Add(vec![T(0), T(2), O(1)])),
                instruction(T(0), Op::Powi(T(0), -3)),
                instruction(O(0), Op::Mul(vec![O(0), T(0)])),
            ],
        }
    }

    #[test]
    fn gives_the_tapes_own_bits() {
        let tape = every_kind_of_operation();
        for fixed in [0..0, 2..3, 0..3] {
            let (registers, mut file) = RegisterTape::new(&tape, fixed.clone()).expect("small");
            for inputs in [[0.3, 1.7, -0.2], [-1.0, 0.5, 4.0], [2.0, 0.0, 1e-3]] {
                let expected = tape.evaluate_alloc(&inputs);
                registers.inputs(&mut file).copy_from_slice(&inputs);
                // The fixed inputs changed: prepare again.
                registers.prepare(&mut file);
                registers.evaluate(&mut file);
                let got = registers.outputs(&file).to_vec();
                assert_eq!(got.len(), expected.len());
                for (g, e) in got.iter().zip(&expected) {
                    assert_eq!(
                        g.to_bits(),
                        e.to_bits(),
                        "{fixed:?}: {got:?} vs {expected:?}"
                    );
                }
                // A second call without preparing gives the same.
                registers.evaluate(&mut file);
                assert_eq!(registers.outputs(&file), &got[..]);
            }
            let hoisted = registers.prepared.len();
            match fixed.len() {
                0 => assert_eq!(hoisted, 0),
                1 => assert_eq!(
                    hoisted, 4,
                    "the first two, T(0) = T(2) + C(0) and its power"
                ),
                _ => assert_eq!(hoisted, tape.instructions.len()),
            }
        }
    }

    /// A long tape of every operation (every function, whole powers of both signs,
    /// sums and products of up to five), each reading values written anywhere before
    /// it, so that values cross the boundaries between the compiled functions.
    #[cfg(feature = "jit")]
    fn long_tape(instructions: usize) -> Tape {
        use Slot::{Constant as C, Input as I, Output as O, Temp as T};
        let functions = super::compiled::FUNCTIONS;
        let (temps, outputs) = (40, 7);
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut below = move |bound: usize| {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 33) as usize % bound
        };
        // Kept in [0.5, 2.5] after every operation (cos, then 1.5 added), so none
        // overflows or leaves its domain; the inputs too.
        let squashed = |target: Slot| {
            [
                Instruction {
                    target,
                    op: Op::Call(crate::equations::Function::Cos, target),
                },
                Instruction {
                    target,
                    op: Op::Add(vec![target, C(2)]),
                },
            ]
        };
        let mut code = Vec::new();
        for i in 0..3 {
            code.push(Instruction {
                target: T(i),
                op: Op::Copy(I(i)),
            });
            code.extend(squashed(T(i)));
        }
        let mut written = vec![T(0), T(1), T(2), C(0), C(1)];
        for k in 0..instructions {
            let mut picks = |count: usize| -> Vec<Slot> {
                (0..count).map(|_| written[below(written.len())]).collect()
            };
            let op = match k % 7 {
                0 | 1 => Op::Add(picks(2 + k % 4)),
                2 | 3 => Op::Mul(picks(2 + k % 4)),
                4 => Op::Call(functions[k / 7 % functions.len()], picks(1)[0]),
                5 => Op::Powi(picks(1)[0], (k / 7 % 7) as i64 - 3),
                _ => Op::Powf(picks(1)[0], C(1)),
            };
            let target = if k % 5 == 0 {
                O(below(outputs))
            } else {
                T(below(temps))
            };
            code.push(Instruction { target, op });
            code.extend(squashed(target));
            written.push(target);
        }
        Tape {
            inputs: 3,
            outputs,
            temps,
            constants: vec![0.25, 0.75, 1.5],
            instructions: code,
        }
    }

    /// The compiled code against the register interpreter, bit for bit: the small tape
    /// of every kind of operation, and a long one over many compiled functions, with each
    /// choice of fixed inputs; a register file of another length is refused.
    #[cfg(feature = "jit")]
    #[test]
    fn compiled_code_gives_the_interpreters_bits() {
        use super::compiled::CompiledTape;
        for tape in [every_kind_of_operation(), long_tape(3000)] {
            for fixed in [0..0, 2..3, 0..3] {
                let (program, mut interpreted) =
                    RegisterTape::new(&tape, fixed.clone()).expect("small");
                let code = CompiledTape::new(&program, interpreted.len()).expect("compiles");
                let mut compiled = interpreted.clone();
                for inputs in [[0.3, 1.7, -0.2], [-1.0, 0.5, 4.0], [2.0, 0.0, 1e-3]] {
                    for file in [&mut interpreted, &mut compiled] {
                        program.inputs(file).copy_from_slice(&inputs);
                        program.prepare(file);
                    }
                    program.evaluate(&mut interpreted);
                    code.evaluate(&mut compiled).expect("its own register file");
                    let (want, got) = (program.outputs(&interpreted), program.outputs(&compiled));
                    assert!(want.iter().all(|x| x.is_finite()), "{want:?}");
                    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(got), bits(want), "{fixed:?} {inputs:?}");
                }
                let mut short = vec![0.0; compiled.len() - 1];
                assert!(code.evaluate(&mut short).is_err());
            }
        }
    }
}
