//! The interpreted path: any model's equations IR, run through its tapes.

use super::registers::RegisterTape;
#[cfg(feature = "jit")]
use super::registers::compiled::{CompileError, CompiledTape};
use super::{
    GuardInfo, HybridSystem, ImplicitSystem, InputOutputJacobians, ModeInfo,
    ParameterSensitivities, Pattern, SparseLu, SystemError, TimeFunction, expect_len,
};
use crate::equations::{Equations, InconsistentEquations, Layout, ModeEquations, Tape, solve_mass};

/// The tapes of a mode, by what they compute.
#[derive(Debug, Clone, Copy)]
enum Which {
    Dynamics,
    Outputs,
    Jacobian,
    Sensitivity,
    InputOutput,
}

impl Which {
    const ALL: [Which; 5] = [
        Which::Dynamics,
        Which::Outputs,
        Which::Jacobian,
        Which::Sensitivity,
        Which::InputOutput,
    ];

    fn of(self, mode: &ModeEquations) -> Option<&Tape> {
        match self {
            Which::Dynamics => Some(&mode.tapes.dynamics),
            Which::Outputs => Some(&mode.tapes.outputs),
            Which::Jacobian => Some(&mode.tapes.jacobian),
            Which::Sensitivity => Some(&mode.tapes.sensitivity),
            Which::InputOutput => mode.io_jacobians.as_ref().map(|io| &io.tape),
        }
    }
}

/// How an [`InterpretedSystem`] runs its tapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Execution {
    /// Compiled to machine code (Cranelift; graphsim-core's `jit` feature, which the
    /// `graphsim` tool and the Python package turn on), with the same results to the bit
    /// as the interpreter. A tape is compiled on a thread of its own once it has run
    /// 5000 times (by this system and its clones together), the interpreter running it
    /// until the code is ready; [`InterpretedSystem::compile`] compiles them all at once
    /// instead. Without the feature, or on a processor Cranelift does not know, the
    /// interpreter runs throughout.
    #[default]
    Compiled,
    /// The register interpreter alone: the reference the compiled code is checked against.
    Interpreted,
}

/// The variable that picks an [`Execution`] for the tool and the Python package.
pub const EXECUTION_VARIABLE: &str = "GRAPHSIM_EXECUTION";

/// A value of [`EXECUTION_VARIABLE`] that names no [`Execution`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{EXECUTION_VARIABLE} is {0:?}: it may be `compiled` (the default) or `interpreted`")]
pub struct UnknownExecution(pub std::ffi::OsString);

impl Execution {
    /// The execution [`EXECUTION_VARIABLE`] asks for: `compiled` (the default, also when
    /// it is unset) or `interpreted`.
    pub fn from_environment() -> Result<Execution, UnknownExecution> {
        let Some(value) = std::env::var_os(EXECUTION_VARIABLE) else {
            return Ok(Execution::Compiled);
        };
        match value.to_str() {
            Some("compiled") => Ok(Execution::Compiled),
            Some("interpreted") => Ok(Execution::Interpreted),
            _ => Err(UnknownExecution(value)),
        }
    }

    /// Its name in the variable and in Python's `Model.execution`.
    pub fn name(self) -> &'static str {
        match self {
            Execution::Compiled => "compiled",
            Execution::Interpreted => "interpreted",
        }
    }
}

/// A tape in the interpreter's form with its register file.
#[derive(Debug, Clone)]
struct Program {
    tape: RegisterTape,
    registers: Vec<f64>,
    /// Whether the registers hold what depends on the parameters in use.
    prepared: bool,
    /// The tape as machine code, compiled on a thread of its own once the tape has run
    /// often enough, and shared by the system's clones (their register files are laid
    /// out alike).
    #[cfg(feature = "jit")]
    machine_code: std::sync::Arc<MachineCode>,
}

/// A tape's machine code, once compiled, and how many times the tape has run before.
#[cfg(feature = "jit")]
#[derive(Debug, Default)]
struct MachineCode {
    code: std::sync::OnceLock<Result<CompiledTape, CompileError>>,
    calls: std::sync::atomic::AtomicU64,
}

/// The interpreted runs of a tape after which it is compiled. Compiling a tape takes
/// about as long as interpreting it 5,000 (the 1000-stage ladder) to 20,000 times (the
/// torque converter; `compile_tapes` and `rate` in BENCHMARKS.md): compiling once a
/// tape has spent about that long interpreted bounds the cost of a wrong guess at the
/// run's length to the compilation itself, and a run shorter than that (a stiff run of
/// a few hundred steps) never pays it.
#[cfg(feature = "jit")]
const CALLS_BEFORE_COMPILING: u64 = 5000;

#[cfg(feature = "jit")]
impl MachineCode {
    /// The code, compiled here unless another thread has it or is making it (then this
    /// waits for it).
    fn wait(&self, tape: &RegisterTape, registers: usize) -> Result<&CompiledTape, &CompileError> {
        self.code
            .get_or_init(|| CompiledTape::new(tape, registers))
            .as_ref()
    }

    /// Counts an interpreted run of `tape`; at the [`CALLS_BEFORE_COMPILING`]th, compiles
    /// it on a thread of its own. The interpreter runs the calls until the code is there,
    /// so no call waits for it, and the run switches to the code (the same bits) as soon
    /// as it is ready.
    fn count(self: &std::sync::Arc<Self>, tape: &RegisterTape, registers: usize) {
        use std::sync::atomic::Ordering;
        if self.calls.fetch_add(1, Ordering::Relaxed) + 1 != CALLS_BEFORE_COMPILING {
            return;
        }
        let (code, tape_copy) = (std::sync::Arc::clone(self), tape.clone());
        let spawned = std::thread::Builder::new()
            .name("graphsim-jit".to_owned())
            .spawn(move || {
                let _ = code.wait(&tape_copy, registers);
            });
        if spawned.is_err() {
            // No thread to be had: compile here, this once.
            let _ = self.wait(tape, registers);
        }
    }
}

impl Program {
    fn new(tape: RegisterTape, registers: Vec<f64>) -> Program {
        Program {
            tape,
            registers,
            prepared: false,
            #[cfg(feature = "jit")]
            machine_code: Default::default(),
        }
    }

    /// The tape compiled (now, unless it already is), or why it could not be.
    #[cfg(feature = "jit")]
    fn machine_code(&self) -> Result<&CompiledTape, &CompileError> {
        self.machine_code.wait(&self.tape, self.registers.len())
    }

    /// Runs the tape over its registers, whose inputs are set.
    fn evaluate(&mut self, execution: Execution) {
        if !self.prepared {
            self.tape.prepare(&mut self.registers);
            self.prepared = true;
        }
        #[cfg(feature = "jit")]
        if execution == Execution::Compiled {
            match self.machine_code.code.get() {
                Some(Ok(code)) => {
                    if code.evaluate(&mut self.registers).is_ok() {
                        return;
                    }
                }
                Some(Err(_)) => {}
                None => self.machine_code.count(&self.tape, self.registers.len()),
            }
        }
        #[cfg(not(feature = "jit"))]
        let _ = execution;
        self.tape.evaluate(&mut self.registers);
    }
}

/// Runs the equations IR directly, without generated code: for models just written.
#[derive(Debug, Clone)]
pub struct InterpretedSystem {
    equations: Equations,
    modes: Vec<ModeInfo>,
    output_names: Vec<String>,
    input_names: Vec<String>,
    parameter_names: Vec<String>,
    /// Per mode, the model-order index of each parameter its sensitivity tape covers.
    sensitivity_parameters: Vec<Vec<usize>>,
    /// Per mode, M's factorization over its pattern.
    factors: Vec<SparseLu>,
    /// Per mode, whether `factors` holds its M for the parameters in use: kept between
    /// calls where M depends on the parameters alone, as the generated code keeps it.
    mass_factored: Vec<bool>,
    programs: Programs,
    /// Bounds the dense solve a mass matrix may fall back to.
    limits: crate::Limits,
}

/// The tapes of every mode in the interpreter's form and the parameters they read: apart
/// from the rest of the system, so that a tape's outputs can be read in its registers
/// while the caller works on the system's other parts.
#[derive(Debug, Clone)]
struct Programs {
    parameters: Vec<f64>,
    layouts: Vec<Layout>,
    execution: Execution,
    /// Per mode, its tapes in [`Which::ALL`] order.
    by_mode: Vec<Vec<Option<Program>>>,
}

impl Programs {
    /// Runs one of a mode's tapes; its outputs, where the run left them.
    fn run(
        &mut self,
        which: Which,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
    ) -> Result<&[f64], SystemError> {
        let layout = *self
            .layouts
            .get(mode)
            .ok_or(SystemError::NoSuchMode(mode))?;
        expect_len("the state", q.len(), layout.states)?;
        expect_len("the inputs", u.len(), layout.inputs)?;
        expect_len("the parameters", self.parameters.len(), layout.parameters)?;
        if !qdot.is_empty() {
            expect_len("the state's rate", qdot.len(), layout.states)?;
        }
        let program =
            self.by_mode[mode][which as usize]
                .as_mut()
                .ok_or(SystemError::Unsupported(
                    "input and output Jacobians (derive with them: Options::with_io_jacobians)",
                ))?;
        let inputs = program.tape.inputs(&mut program.registers);
        expect_len("the tape's inputs", inputs.len(), layout.len())?;
        layout.fill(t, q, qdot, u, &self.parameters, inputs);
        program.evaluate(self.execution);
        Ok(program.tape.outputs(&program.registers))
    }

    /// Forgets what was computed for the parameters before.
    fn parameters_changed(&mut self) {
        for program in self.by_mode.iter_mut().flatten().flatten() {
            program.prepared = false;
        }
    }
}

/// What the runtime needs of one mode of the IR.
fn mode_info(m: &ModeEquations) -> ModeInfo {
    let guards = m
        .guards
        .iter()
        .map(|g| GuardInfo::new(g.element.clone(), g.to.clone(), g.direction))
        .collect();
    let pattern = |matrix: &crate::equations::SparseMatrix| -> Vec<(usize, usize)> {
        matrix.entries.iter().map(|e| (e.row, e.column)).collect()
    };
    let info = ModeInfo::new(m.name.clone(), m.elements.clone(), m.states.clone(), guards)
        .with_patterns(
            pattern(&m.mass_matrix),
            pattern(&m.jacobian),
            pattern(&m.mass_jacobian),
        );
    match &m.io_jacobians {
        Some(io) => info.with_io_patterns(
            io.matrices()
                .map(|x| Pattern::new(x.rows, x.columns, pattern(x))),
        ),
        None => info,
    }
}

impl InterpretedSystem {
    /// With the model's parameter values.
    pub fn new(equations: Equations) -> Result<InterpretedSystem, InconsistentEquations> {
        equations.check_consistency()?;
        let parameters = equations.parameter_values();
        let modes: Vec<ModeInfo> = equations.modes.iter().map(mode_info).collect();
        let output_names = equations
            .modes
            .first()
            .map(|m| m.outputs.iter().map(|o| o.name.clone()).collect())
            .unwrap_or_default();
        let input_names = equations.inputs.iter().map(|u| u.name.clone()).collect();
        let parameter_names: Vec<String> = equations
            .parameters
            .iter()
            .map(|p| p.name.clone())
            .collect();
        let sensitivity_parameters = equations
            .modes
            .iter()
            .map(|m| equations.sensitivity_parameters(m))
            .collect();
        let factors: Vec<SparseLu> = modes
            .iter()
            .map(|m| SparseLu::new(m.states.len(), &m.mass.entries))
            .collect();
        let by_mode = equations
            .modes
            .iter()
            .map(|mode| {
                Which::ALL
                    .iter()
                    .map(|which| {
                        let Some(tape) = which.of(mode) else {
                            return Ok(None);
                        };
                        let parameters = mode.layout.parameter(0)..mode.layout.len();
                        let (tape, registers) =
                            RegisterTape::new(tape, parameters).map_err(|_| {
                                InconsistentEquations(format!(
                                    "mode {}: a tape of more than 2³² slots",
                                    mode.name
                                ))
                            })?;
                        Ok(Some(Program::new(tape, registers)))
                    })
                    .collect::<Result<Vec<_>, InconsistentEquations>>()
            })
            .collect::<Result<Vec<_>, InconsistentEquations>>()?;
        let programs = Programs {
            parameters,
            layouts: equations.modes.iter().map(|m| m.layout).collect(),
            execution: Execution::default(),
            by_mode,
        };
        Ok(InterpretedSystem {
            mass_factored: vec![false; factors.len()],
            programs,
            factors,
            equations,
            modes,
            output_names,
            input_names,
            parameter_names,
            sensitivity_parameters,
            limits: crate::Limits::default(),
        })
    }

    /// Bounded by `limits` instead of the defaults.
    pub fn within(mut self, limits: crate::Limits) -> InterpretedSystem {
        self.limits = limits;
        self
    }

    /// Forgets what was computed for the parameters before.
    fn parameters_changed(&mut self) {
        self.mass_factored.fill(false);
        self.programs.parameters_changed();
    }

    /// Runs the tapes as `execution` says from now on.
    pub fn with_execution(mut self, execution: Execution) -> InterpretedSystem {
        self.programs.execution = execution;
        self
    }

    pub fn execution(&self) -> Execution {
        self.programs.execution
    }

    /// Compiles every tape of every mode now rather than in the background once it has run
    /// often (to measure the compilation, or to pay it before a long or timed loop),
    /// waiting for any compilation under way; the first failure, if any.
    #[cfg(feature = "jit")]
    pub fn compile(&self) -> Result<(), CompileError> {
        for program in self.programs.by_mode.iter().flatten().flatten() {
            program.machine_code().map_err(Clone::clone)?;
        }
        Ok(())
    }

    pub fn equations(&self) -> &Equations {
        &self.equations
    }

    /// Sets a parameter by name.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        let i = self
            .parameter_names
            .iter()
            .position(|p| p == name)
            .ok_or_else(|| UnknownParameter(name.to_owned()))?;
        self.programs.parameters[i] = value;
        self.parameters_changed();
        Ok(())
    }
}

/// A parameter name the model does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the model has no parameter `{0}`")]
pub struct UnknownParameter(pub String);

impl HybridSystem for InterpretedSystem {
    fn modes(&self) -> &[ModeInfo] {
        &self.modes
    }

    fn output_names(&self) -> &[String] {
        &self.output_names
    }

    fn input_names(&self) -> &[String] {
        &self.input_names
    }

    fn parameter_names(&self) -> &[String] {
        &self.parameter_names
    }

    fn parameters(&self) -> &[f64] {
        &self.programs.parameters
    }

    fn set_parameters(&mut self, values: &[f64]) -> Result<(), SystemError> {
        expect_len(
            "the parameters",
            values.len(),
            self.programs.parameters.len(),
        )?;
        self.programs.parameters.copy_from_slice(values);
        self.parameters_changed();
        Ok(())
    }

    fn rate(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), SystemError> {
        let values = self.programs.run(Which::Dynamics, mode, t, q, &[], u)?;
        let n = q.len();
        expect_len("the state's rate", qdot.len(), n)?;
        let entries = self.modes[mode].mass.len();
        let (m, f) = values.split_at(entries);
        qdot.copy_from_slice(&f[..n]);
        let factors = &mut self.factors[mode];
        let fresh = !self.mass_factored[mode];
        let factored = !fresh || factors.factor(m).is_ok();
        if fresh && factored {
            self.mass_factored[mode] = self.equations.modes[mode].constant_mass;
        }
        if factored && factors.substitute(qdot).is_ok() {
            return Ok(());
        }
        // Without pivoting the sparse solve can miss a matrix that only needs rows
        // swapped; a dense solve with pivoting settles it, where its cube is affordable.
        self.limits.check(
            "dense_states",
            "the states of a mass matrix the sparse solve cannot factor without row exchanges, solved densely at every evaluation",
            n as u64,
        )?;
        let dense = self.modes[mode].mass.dense(m);
        let x = solve_mass(n, &dense, &f[..n])?;
        qdot.copy_from_slice(&x);
        Ok(())
    }

    fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        let values = self.programs.run(Which::Outputs, mode, t, q, qdot, u)?;
        let written = values.len();
        if out.len() < written {
            return Err(SystemError::Length {
                what: "the outputs",
                expected: written,
                got: out.len(),
            });
        }
        out[..written].copy_from_slice(values);
        Ok(())
    }

    /// The IR's tape for the expression, over the parameters in use now.
    fn scenario_input(&self, scenario: &str, input: &str) -> Option<TimeFunction> {
        let entry = self
            .equations
            .scenario_inputs
            .iter()
            .find(|s| s.scenario == scenario && s.input == input)?;
        let tape = entry.tape.clone();
        let parameters = self.programs.parameters.clone();
        let scratch = std::cell::RefCell::new((
            vec![0.0; 1 + parameters.len()],
            vec![0.0; tape.temps],
            vec![0.0; tape.outputs],
        ));
        Some(Box::new(move |t| {
            let mut guard = scratch.borrow_mut();
            let (input, temps, out) = &mut *guard;
            input[0] = t;
            input[1..].copy_from_slice(&parameters);
            tape.evaluate(input, temps, out);
            out[0]
        }))
    }

    fn implicit(&mut self) -> Option<&mut dyn ImplicitSystem> {
        Some(self)
    }

    fn sensitivities(&mut self) -> Option<&mut dyn ParameterSensitivities> {
        if self.equations.sensitivities_derived {
            Some(self)
        } else {
            None
        }
    }

    fn io_jacobians(&mut self) -> Option<&mut dyn InputOutputJacobians> {
        let derived = self
            .equations
            .modes
            .iter()
            .all(|m| m.io_jacobians.is_some());
        if derived { Some(self) } else { None }
    }
}

impl InputOutputJacobians for InterpretedSystem {
    fn io_jacobians(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        let values = self.programs.run(Which::InputOutput, mode, t, q, qdot, u)?;
        let entries: usize = self.modes[mode].io.iter().map(Pattern::len).sum();
        expect_len(
            "the input and output Jacobians' entries",
            out.len(),
            entries,
        )?;
        out.copy_from_slice(&values[..entries]);
        Ok(())
    }
}

impl ImplicitSystem for InterpretedSystem {
    fn mass_and_rhs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
    ) -> Result<(), SystemError> {
        let values = self.programs.run(Which::Dynamics, mode, t, q, &[], u)?;
        let entries = self.modes[mode].mass.len();
        expect_len("M's entries", m.len(), entries)?;
        expect_len("f", f.len(), q.len())?;
        m.copy_from_slice(&values[..entries]);
        f.copy_from_slice(&values[entries..entries + q.len()]);
        Ok(())
    }

    fn jacobians(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        df: &mut [f64],
        dmv: &mut [f64],
    ) -> Result<(), SystemError> {
        let values = self.programs.run(Which::Jacobian, mode, t, q, qdot, u)?;
        let info = &self.modes[mode];
        expect_len("df/dq's entries", df.len(), info.jacobian.len())?;
        expect_len("d(Mv)/dq's entries", dmv.len(), info.mass_jacobian.len())?;
        let split = df.len();
        df.copy_from_slice(&values[..split]);
        dmv.copy_from_slice(&values[split..split + dmv.len()]);
        Ok(())
    }
}

impl ParameterSensitivities for InterpretedSystem {
    fn parameter_derivatives(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        let n = q.len();
        expect_len("the forcing", out.len(), n * self.programs.parameters.len())?;
        let values = self.programs.run(Which::Sensitivity, mode, t, q, qdot, u)?;
        out.fill(0.0);
        for (slot, &p) in self.sensitivity_parameters[mode].iter().enumerate() {
            let (df, dmv) = (&values[2 * n * slot..], &values[2 * n * slot + n..]);
            for j in 0..n {
                out[p * n + j] = df[j] - dmv[j];
            }
        }
        Ok(())
    }
}
