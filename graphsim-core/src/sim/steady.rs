//! Steady states and the steady characteristic of a two-shaft machine.
//!
//! A steady state of `M q̇ = f(q, u)` is a root of `f`: with some states held (the shaft
//! speeds) and some inputs free (the torques that hold them), the remaining states and
//! the free inputs solve `f = 0` by Newton's method with the generated ∂f/∂q. A mode's
//! steady state counts only where the mode holds: no guard of it is past its surface
//! (a locked clutch with a reaction of the wrong sign, a free one turning backwards).

use super::HybridSystem;
use super::SystemError;
use super::switching::inconsistent_guard;
use crate::model::Characteristic;

/// A steady operating point.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SteadyState {
    pub mode: usize,
    pub state: Vec<f64>,
    pub inputs: Vec<f64>,
    /// The system's outputs there (with q̇ = 0).
    pub outputs: Vec<f64>,
    /// Whether the mode holds there.
    pub holds: bool,
}

/// What to hold and what to solve for.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SteadyProblem {
    pub mode: usize,
    /// States fixed at their values in the starting state, by index in the mode.
    pub held: Vec<usize>,
    /// Inputs that are unknowns, by index.
    pub free_inputs: Vec<usize>,
}

impl SteadyProblem {
    pub fn new(mode: usize, held: Vec<usize>, free_inputs: Vec<usize>) -> SteadyProblem {
        SteadyProblem {
            mode,
            held,
            free_inputs,
        }
    }
}

const MAX_NEWTON_STEPS: usize = 100;

/// Why no steady state was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SteadyError {
    #[error(
        "mode {mode} has {equations} equations but {unknowns} unknowns ({states} states, {inputs} inputs)"
    )]
    Unbalanced {
        mode: String,
        equations: usize,
        unknowns: usize,
        states: usize,
        inputs: usize,
    },
    #[error("the equations cannot be evaluated at the starting point")]
    Unevaluable,
    #[error("the steady equations are singular here")]
    Singular,
    #[error("Newton's method stalled")]
    Stalled,
    #[error(
        "Newton's method did not converge in {steps} steps: the residual of equation {equation} is still {residual:.3e}"
    )]
    NotConverged {
        steps: usize,
        /// The equation (a state's row of f) farthest from balance, counted from 0.
        equation: usize,
        residual: f64,
    },
    #[error("the characteristic's {what} `{name}` is not one of the system's")]
    UnknownName { what: &'static str, name: String },
    #[error("`{name}` is not a state of mode {mode}")]
    NotAState { name: String, mode: String },
    #[error(transparent)]
    System(#[from] SystemError),
}

/// The unknowns of a steady problem: the free states, then the free inputs.
struct Unknowns<'p> {
    free_states: Vec<usize>,
    free_inputs: &'p [usize],
}

impl Unknowns<'_> {
    /// Takes `scale` times `step` off the unknowns.
    fn apply(&self, q: &mut [f64], u: &mut [f64], step: &nalgebra::DVector<f64>, scale: f64) {
        for (k, &i) in self.free_states.iter().enumerate() {
            q[i] -= scale * step[k];
        }
        for (k, &j) in self.free_inputs.iter().enumerate() {
            u[j] -= scale * step[self.free_states.len() + k];
        }
    }

    /// Whether the step (scaled) is negligible against the unknowns' values.
    fn step_is_small(
        &self,
        q: &[f64],
        u: &[f64],
        step: &nalgebra::DVector<f64>,
        scale: f64,
    ) -> bool {
        self.free_states
            .iter()
            .enumerate()
            .map(|(k, &i)| (step[k] * scale, q[i]))
            .chain(
                self.free_inputs
                    .iter()
                    .enumerate()
                    .map(|(k, &j)| (step[self.free_states.len() + k] * scale, u[j])),
            )
            .all(|(dz, z)| dz.abs() <= 1e-12 * z.abs().max(1e-9))
    }
}

/// f at (q, u) with q̇ = 0, if it can be evaluated and is finite.
fn residual(system: &mut dyn HybridSystem, mode: usize, q: &[f64], u: &[f64]) -> Option<Vec<f64>> {
    let entries = system.modes()[mode].mass.len();
    let (mut m, mut f) = (vec![0.0; entries], vec![0.0; q.len()]);
    let implicit = system.implicit()?;
    (implicit
        .mass_and_rhs(mode, 0.0, q, u, &mut m, &mut f)
        .is_ok()
        && f.iter().all(|x| x.is_finite()))
    .then_some(f)
}

fn norm(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// ∂f/∂(unknowns): ∂f/∂q from the generated Jacobian (q̇ = 0, so ∂(M q̇)/∂q vanishes);
/// ∂f/∂u by central differences (drivers enter f linearly, so these are exact to
/// rounding).
fn newton_matrix(
    system: &mut dyn HybridSystem,
    mode: usize,
    unknowns: &Unknowns<'_>,
    q: &[f64],
    u: &[f64],
) -> Result<nalgebra::DMatrix<f64>, SteadyError> {
    let n = q.len();
    let info = &system.modes()[mode];
    let (jacobian, mass_jacobian) = (info.jacobian.clone(), info.mass_jacobian.clone());
    let (mut df, mut dmv) = (vec![0.0; jacobian.len()], vec![0.0; mass_jacobian.len()]);
    system
        .implicit()
        .ok_or(SystemError::Unsupported("the Jacobians"))?
        .jacobians(mode, 0.0, q, &vec![0.0; n], u, &mut df, &mut dmv)?;
    let jacobians = jacobian.dense(&df);
    let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
    for (column, &j) in unknowns.free_states.iter().enumerate() {
        for i in 0..n {
            a[(i, column)] = jacobians[i * n + j];
        }
    }
    for (k, &j) in unknowns.free_inputs.iter().enumerate() {
        let h = 1e-6 * u[j].abs().max(1.0);
        let (mut up, mut down) = (u.to_vec(), u.to_vec());
        up[j] += h;
        down[j] -= h;
        let (Some(fu), Some(fd)) = (
            residual(system, mode, q, &up),
            residual(system, mode, q, &down),
        ) else {
            return Err(SteadyError::Unevaluable);
        };
        for i in 0..n {
            a[(i, unknowns.free_states.len() + k)] = (fu[i] - fd[i]) / (2.0 * h);
        }
    }
    Ok(a)
}

/// Solves for a steady state from the starting point (`state`, `inputs`); the held
/// states and the fixed inputs keep their values. An error says why Newton failed.
pub fn solve_steady(
    system: &mut dyn HybridSystem,
    problem: &SteadyProblem,
    state: &[f64],
    inputs: &[f64],
) -> Result<SteadyState, SteadyError> {
    let mode = problem.mode;
    let n = system.modes()[mode].states.len();
    let unknowns = Unknowns {
        free_states: (0..n).filter(|i| !problem.held.contains(i)).collect(),
        free_inputs: &problem.free_inputs,
    };
    let count = unknowns.free_states.len() + problem.free_inputs.len();
    if count != n {
        return Err(SteadyError::Unbalanced {
            mode: system.modes()[mode].name.clone(),
            equations: n,
            unknowns: count,
            states: unknowns.free_states.len(),
            inputs: problem.free_inputs.len(),
        });
    }
    let (mut q, mut u) = (state.to_vec(), inputs.to_vec());
    if count == 0 {
        return steady_state(system, mode, q, u);
    }
    let mut r = residual(system, mode, &q, &u).ok_or(SteadyError::Unevaluable)?;
    let start = r.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    for _ in 0..MAX_NEWTON_STEPS {
        let a = newton_matrix(system, mode, &unknowns, &q, &u)?;
        let step = a
            .full_piv_lu()
            .solve(&nalgebra::DVector::from_column_slice(&r))
            .ok_or(SteadyError::Singular)?;
        let scale = backtrack(system, mode, &unknowns, &mut q, &mut u, &mut r, &step)?;
        if unknowns.step_is_small(&q, &u, &step, scale) {
            let terms = term_sizes(system, mode, &unknowns, &q, &u, &r);
            if unbalanced(&r, &terms, start).is_none() {
                return steady_state(system, mode, q, u);
            }
        }
    }
    let terms = term_sizes(system, mode, &unknowns, &q, &u, &r);
    let (equation, residual) = unbalanced(&r, &terms, start).unwrap_or((0, 0.0));
    Err(SteadyError::NotConverged {
        steps: MAX_NEWTON_STEPS,
        equation,
        residual,
    })
}

/// The equation farthest from balance and its residual, if any is: a small step alone
/// does not make a steady state (a wrong or badly scaled Jacobian gives small steps far
/// from a root), so each equation's residual is judged against the size of its terms
/// (see [`term_sizes`]), or against the residual at the start.
fn unbalanced(r: &[f64], terms: &[f64], start: f64) -> Option<(usize, f64)> {
    r.iter()
        .zip(terms)
        .enumerate()
        .filter(|&(_, (ri, term))| ri.abs() > 1e-9 * term + 1e-12 * start)
        .max_by(|x, y| x.1.0.abs().total_cmp(&y.1.0.abs()))
        .map(|(i, (ri, _))| (i, *ri))
}

/// How large each equation's terms are at (q, u), from f itself rather than the
/// Jacobian (which the check must not trust): for each unknown, twice the change in f
/// when that unknown is halved, summed. The terms that do not move with the unknowns
/// balance those that do, so this is the scale of the whole equation.
fn term_sizes(
    system: &mut dyn HybridSystem,
    mode: usize,
    unknowns: &Unknowns<'_>,
    q: &[f64],
    u: &[f64],
    r: &[f64],
) -> Vec<f64> {
    let mut terms = vec![0.0; r.len()];
    let mut add = |halved: Option<Vec<f64>>| {
        for (term, (at, half)) in terms
            .iter_mut()
            .zip(r.iter().zip(halved.unwrap_or_default()))
        {
            *term += 2.0 * (at - half).abs();
        }
    };
    for &i in &unknowns.free_states {
        let mut halved = q.to_vec();
        halved[i] *= 0.5;
        add(residual(system, mode, &halved, u));
    }
    for &j in unknowns.free_inputs {
        let mut halved = u.to_vec();
        halved[j] *= 0.5;
        add(residual(system, mode, q, &halved));
    }
    terms
}

/// Backtracking: halves the Newton step until the residual falls; returns the scale
/// taken, with the unknowns and the residual moved there.
fn backtrack(
    system: &mut dyn HybridSystem,
    mode: usize,
    unknowns: &Unknowns<'_>,
    q: &mut [f64],
    u: &mut [f64],
    r: &mut Vec<f64>,
    step: &nalgebra::DVector<f64>,
) -> Result<f64, SteadyError> {
    let mut scale = 1.0;
    let before = norm(r);
    let (q0, u0) = (q.to_vec(), u.to_vec());
    loop {
        unknowns.apply(q, u, step, scale);
        match residual(system, mode, q, u) {
            Some(next) if norm(&next) <= before || scale < 1e-4 => {
                *r = next;
                return Ok(scale);
            }
            _ => {
                q.copy_from_slice(&q0);
                u.copy_from_slice(&u0);
                scale *= 0.5;
                if scale < 1e-4 {
                    return Err(SteadyError::Stalled);
                }
            }
        }
    }
}

/// The steady state at (q, u) with its outputs, and whether its mode holds there.
fn steady_state(
    system: &mut dyn HybridSystem,
    mode: usize,
    q: Vec<f64>,
    u: Vec<f64>,
) -> Result<SteadyState, SteadyError> {
    let n_out = system.output_names().len();
    let guards = system.modes()[mode].guards.len();
    let mut out = vec![0.0; n_out + guards];
    system.outputs(mode, 0.0, &q, &vec![0.0; q.len()], &u, &mut out)?;
    let holds = inconsistent_guard(&system.modes()[mode], &out, n_out, None).is_none();
    out.truncate(n_out);
    Ok(SteadyState {
        mode,
        state: q,
        inputs: u,
        outputs: out,
        holds,
    })
}

/// One point of a characteristic.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CharacteristicPoint {
    pub speed_ratio: f64,
    /// Output torque carried per input torque, −τ_out/τ_in.
    pub torque_ratio: f64,
    /// Input speed in rpm over √(input torque in N·m).
    pub capacity_factor: f64,
    pub efficiency: f64,
    pub input_torque: f64,
    pub output_torque: f64,
    pub steady: SteadyState,
}

/// A characteristic over speed ratios, with where the mode changes along it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CharacteristicMap {
    pub input_speed: f64,
    pub points: Vec<CharacteristicPoint>,
    /// Speed ratios where the operating mode changes (a converter's coupling point),
    /// each with the modes on either side.
    pub transitions: Vec<(f64, usize, usize)>,
    /// Speed ratios where no mode has a steady state that holds.
    pub unresolved: Vec<f64>,
    /// The first speed ratio at which the input shaft no longer drives (the steady flow
    /// has stopped and no torque passes): the map ends there.
    pub no_torque_from: Option<f64>,
}

/// The input indices of the two torques.
struct Names {
    input_torque: usize,
    output_torque: usize,
}

/// A mode's state by name, the guess for the next point.
fn named_state(system: &dyn HybridSystem, mode: usize, state: &[f64]) -> Vec<(String, f64)> {
    system.modes()[mode]
        .states
        .iter()
        .zip(state)
        .map(|(s, v)| (s.name.clone(), *v))
        .collect()
}

fn position(names: &[String], name: &str, what: &'static str) -> Result<usize, SteadyError> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| SteadyError::UnknownName {
            what,
            name: name.to_owned(),
        })
}

/// The steady characteristic at `input_speed` over the speed ratios, continuing each
/// point from the one before it (its mode first).
pub fn characteristic(
    system: &mut dyn HybridSystem,
    spec: &Characteristic,
    input_speed: f64,
    ratios: &[f64],
) -> Result<CharacteristicMap, SteadyError> {
    let inputs = system.input_names().to_vec();
    let names = Names {
        input_torque: position(&inputs, &spec.input.torque, "input torque")?,
        output_torque: position(&inputs, &spec.output.torque, "output torque")?,
    };
    let mut guess_state: Vec<(String, f64)> = spec.guess.clone();
    let mut guess_inputs = vec![0.0; inputs.len()];
    let mut previous_mode: Option<usize> = None;
    let mut points: Vec<CharacteristicPoint> = Vec::new();
    let mut transitions = Vec::new();
    let mut unresolved = Vec::new();
    let mut no_torque_from = None;
    let mut largest_drive = 0.0f64;
    for &ratio in ratios {
        let mut order: Vec<usize> = previous_mode.into_iter().collect();
        order.extend((0..system.modes().len()).filter(|m| Some(*m) != previous_mode));
        let mut found = None;
        for mode in order {
            if let Ok(s) = steady_at(
                system,
                spec,
                &names,
                mode,
                input_speed,
                ratio,
                &guess_state,
                &guess_inputs,
            ) && s.holds
            {
                found = Some(s);
                break;
            }
        }
        let Some(steady) = found else {
            unresolved.push(ratio);
            continue;
        };
        let drives = steady.inputs[names.input_torque];
        largest_drive = largest_drive.max(drives);
        if drives <= 1e-6 * largest_drive {
            no_torque_from = Some(ratio);
            break;
        }
        if let (Some(before), Some(last)) = (previous_mode, points.last())
            && before != steady.mode
        {
            let at = transition(
                system,
                spec,
                &names,
                before,
                input_speed,
                [last.speed_ratio, ratio],
                &last.steady,
            );
            transitions.push((at, before, steady.mode));
        }
        previous_mode = Some(steady.mode);
        guess_state = named_state(system, steady.mode, &steady.state);
        guess_inputs.clone_from(&steady.inputs);
        points.push(point(&names, input_speed, ratio, steady));
    }
    Ok(CharacteristicMap {
        input_speed,
        points,
        transitions,
        unresolved,
        no_torque_from,
    })
}

fn point(names: &Names, input_speed: f64, ratio: f64, steady: SteadyState) -> CharacteristicPoint {
    let input_torque = steady.inputs[names.input_torque];
    let output_torque = steady.inputs[names.output_torque];
    let torque_ratio = -output_torque / input_torque;
    let rpm = input_speed * 60.0 / (2.0 * std::f64::consts::PI);
    CharacteristicPoint {
        speed_ratio: ratio,
        torque_ratio,
        capacity_factor: if input_torque > 0.0 {
            rpm / input_torque.sqrt()
        } else {
            f64::NAN
        },
        efficiency: torque_ratio * ratio,
        input_torque,
        output_torque,
        steady,
    }
}

#[allow(clippy::too_many_arguments)]
fn steady_at(
    system: &mut dyn HybridSystem,
    spec: &Characteristic,
    names: &Names,
    mode: usize,
    input_speed: f64,
    ratio: f64,
    guess_state: &[(String, f64)],
    guess_inputs: &[f64],
) -> Result<SteadyState, SteadyError> {
    let states = &system.modes()[mode].states;
    let index = |name: &str| {
        states
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| SteadyError::NotAState {
                name: name.to_owned(),
                mode: system.modes()[mode].name.clone(),
            })
    };
    let (a, b) = (index(&spec.input.speed)?, index(&spec.output.speed)?);
    let mut q: Vec<f64> = states
        .iter()
        .map(|s| {
            guess_state
                .iter()
                .find(|(n, _)| *n == s.name)
                .map_or(0.0, |(_, v)| *v)
        })
        .collect();
    q[a] = input_speed;
    q[b] = ratio * input_speed;
    let problem = SteadyProblem {
        mode,
        held: vec![a, b],
        free_inputs: vec![names.input_torque, names.output_torque],
    };
    solve_steady(system, &problem, &q, guess_inputs)
}

/// The speed ratio in `[lo, hi]` where mode `mode` stops holding, by bisection.
fn transition(
    system: &mut dyn HybridSystem,
    spec: &Characteristic,
    names: &Names,
    mode: usize,
    input_speed: f64,
    [mut lo, mut hi]: [f64; 2],
    start: &SteadyState,
) -> f64 {
    let mut guess = named_state(system, mode, &start.state);
    let mut inputs = start.inputs.clone();
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        match steady_at(system, spec, names, mode, input_speed, mid, &guess, &inputs) {
            Ok(s) if s.holds => {
                lo = mid;
                guess = named_state(system, mode, &s.state);
                inputs = s.inputs;
            }
            _ => hi = mid,
        }
        if hi - lo <= 1e-12 {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::VariableKind;
    use crate::equations::StateVariable;
    use crate::sim::{ImplicitSystem, ModeInfo};

    /// f(z) = target − z, whose Jacobian it states as `claimed_slope` (−1 when honest).
    struct Line {
        modes: Vec<ModeInfo>,
        target: f64,
        claimed_slope: f64,
    }

    impl Line {
        fn new(target: f64, claimed_slope: f64) -> Line {
            let state = StateVariable::new("z", "e", VariableKind::Across);
            let mode = ModeInfo::new("default", Vec::new(), vec![state], Vec::new()).with_patterns(
                vec![(0, 0)],
                vec![(0, 0)],
                Vec::new(),
            );
            Line {
                modes: vec![mode],
                target,
                claimed_slope,
            }
        }

        fn f(&self, q: &[f64]) -> f64 {
            self.target - q[0]
        }
    }

    impl HybridSystem for Line {
        fn modes(&self) -> &[ModeInfo] {
            &self.modes
        }
        fn parameter_names(&self) -> &[String] {
            &[]
        }
        fn parameters(&self) -> &[f64] {
            &[]
        }
        fn set_parameters(&mut self, _: &[f64]) -> Result<(), SystemError> {
            Ok(())
        }
        fn output_names(&self) -> &[String] {
            &[]
        }
        fn input_names(&self) -> &[String] {
            &[]
        }
        fn rate(
            &mut self,
            _: usize,
            _: f64,
            q: &[f64],
            _: &[f64],
            qdot: &mut [f64],
        ) -> Result<(), SystemError> {
            qdot[0] = self.f(q);
            Ok(())
        }
        fn outputs(
            &mut self,
            _: usize,
            _: f64,
            _: &[f64],
            _: &[f64],
            _: &[f64],
            _: &mut [f64],
        ) -> Result<(), SystemError> {
            Ok(())
        }
        fn implicit(&mut self) -> Option<&mut dyn ImplicitSystem> {
            Some(self)
        }
    }

    impl ImplicitSystem for Line {
        fn mass_and_rhs(
            &mut self,
            _: usize,
            _: f64,
            q: &[f64],
            _: &[f64],
            m: &mut [f64],
            f: &mut [f64],
        ) -> Result<(), SystemError> {
            m[0] = 1.0;
            f[0] = self.f(q);
            Ok(())
        }
        fn jacobians(
            &mut self,
            _: usize,
            _: f64,
            _: &[f64],
            _: &[f64],
            _: &[f64],
            df: &mut [f64],
            _: &mut [f64],
        ) -> Result<(), SystemError> {
            df[0] = self.claimed_slope;
            Ok(())
        }
    }

    fn solve(system: &mut Line, start: f64) -> Result<SteadyState, SteadyError> {
        solve_steady(
            system,
            &SteadyProblem::new(0, Vec::new(), Vec::new()),
            &[start],
            &[],
        )
    }

    #[test]
    fn an_honest_jacobian_reaches_the_root() {
        let steady = solve(&mut Line::new(1001.0, -1.0), 1000.0).unwrap();
        assert_eq!(steady.state, vec![1001.0]);
    }

    /// A Jacobian 1e10 times too steep makes every step 1e-10 of what it should be:
    /// negligible against z = 1000, while f stays near 1. Judged by the step alone, z =
    /// 1000 would be a steady state.
    #[test]
    fn small_steps_far_from_a_root_are_not_a_steady_state() {
        let error = solve(&mut Line::new(1001.0, -1e10), 1000.0).unwrap_err();
        let SteadyError::NotConverged {
            equation, residual, ..
        } = error
        else {
            panic!("{error}");
        };
        assert_eq!(equation, 0);
        assert!((residual - 1.0).abs() < 1e-6, "{residual}");
    }
}
