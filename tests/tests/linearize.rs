//! Exact linear models against closed forms (the Fig. 2 disk, the RLC network), against
//! central differences of the generated torque converter, and against the nonlinear
//! model's response to a small step.

use crate::common;

use common::model;
use graphsim_core::Limits;
use graphsim_core::sim::{
    HybridSystem, InterpretedSystem, LinearModel, Overrides, Simulation, characteristic, linearize,
};
use graphsim_generated::torque_converter;
use nalgebra::{Complex, DMatrix};

/// The interpreted system of a shipped model with its input and output Jacobians.
fn with_io(name: &str) -> InterpretedSystem {
    let report = graphsim_core::check(&model(name));
    let options = graphsim_symbolic::Options::default().with_io_jacobians();
    let equations =
        graphsim_symbolic::derive_with(report.graph.as_ref().unwrap(), options).unwrap();
    InterpretedSystem::new(equations).unwrap()
}

fn parameter(system: &dyn HybridSystem, name: &str) -> f64 {
    let k = system
        .parameter_names()
        .iter()
        .position(|n| n == name)
        .unwrap();
    system.parameters()[k]
}

fn assert_matrix(found: &DMatrix<f64>, want: &[&[f64]], tolerance: f64, what: &str) {
    assert_eq!(
        (found.nrows(), found.ncols()),
        (want.len(), want[0].len()),
        "{what}"
    );
    for (r, row) in want.iter().enumerate() {
        for (c, w) in row.iter().enumerate() {
            assert!(
                (found[(r, c)] - w).abs() <= tolerance * w.abs().max(1.0),
                "{what}[{r},{c}] = {} want {w}",
                found[(r, c)]
            );
        }
    }
}

fn row_of(model: &LinearModel, output: &str) -> usize {
    model.outputs.iter().position(|n| n == output).unwrap()
}

#[test]
fn the_disk_on_a_spring_has_its_closed_form_linear_model_and_bode_diagram() {
    let mut system = with_io("rotational_msd");
    let (i, k, c) = (
        parameter(&system, "I"),
        parameter(&system, "k"),
        parameter(&system, "c"),
    );
    let lin = linearize(&mut system, 0, 0.0, &[0.0, 0.0], &[0.0], &Limits::default()).unwrap();
    assert_eq!(lin.states, ["omega", "tau_k"]);
    // I ω' = F − τ_k − c ω and τ_k' = k ω.
    assert_matrix(lin.a(), &[&[-c / i, -1.0 / i], &[k, 0.0]], 1e-12, "A");
    assert_matrix(&lin.io.b, &[&[1.0 / i], &[0.0]], 1e-12, "B");
    let (omega, tau) = (row_of(&lin, "omega"), row_of(&lin, "tau_k"));
    assert_eq!(
        lin.io.c.row(omega).iter().copied().collect::<Vec<_>>(),
        [1.0, 0.0]
    );
    assert_eq!(
        lin.io.c.row(tau).iter().copied().collect::<Vec<_>>(),
        [0.0, 1.0]
    );
    assert_eq!((lin.io.d[(omega, 0)], lin.io.d[(tau, 0)]), (0.0, 0.0));
    // λ = −c/2I ± i √(k/I − (c/2I)²).
    let (re, im) = (-c / (2.0 * i), (k / i - (c / (2.0 * i)).powi(2)).sqrt());
    let eigen = lin.eigenvalues();
    assert!(
        (eigen[0].value - Complex::new(re, im)).norm() < 1e-12,
        "{eigen:?}"
    );
    assert!(
        (eigen[1].value - Complex::new(re, -im)).norm() < 1e-12,
        "{eigen:?}"
    );
    assert!((eigen[0].natural_frequency - (k / i).sqrt()).abs() < 1e-12);
    assert!((eigen[0].damping_ratio - c / (2.0 * (k * i).sqrt())).abs() < 1e-12);
    // θ/F = 1/(k − Iω² + icω), and τ_k = kθ.
    let omegas: Vec<f64> = (0..60)
        .map(|j| 10f64.powf(-1.0 + 3.0 * j as f64 / 59.0))
        .collect();
    let response = lin.frequency_response(0, tau, &omegas).unwrap();
    for (w, h) in omegas.iter().zip(&response) {
        let want = Complex::new(k, 0.0) / Complex::new(k - i * w * w, c * w);
        assert!(
            (h - want).norm() <= 1e-10 * want.norm(),
            "ω = {w}: {h} want {want}"
        );
        assert!((h.arg() - want.arg()).abs() < 1e-10);
    }
}

#[test]
fn the_rlc_network_has_its_closed_form_linear_model() {
    let mut system = with_io("rlc_network");
    let [r1, l, c, r2] = ["R1", "L", "C", "R2"].map(|n| parameter(&system, n));
    let lin = linearize(&mut system, 0, 0.0, &[0.0, 0.0], &[0.0], &Limits::default()).unwrap();
    assert_eq!(lin.states, ["u_C", "i_L"]);
    // C u_C' = i_L − u_C/R2 and L i_L' = Vs − R1 i_L − u_C.
    assert_matrix(
        lin.a(),
        &[&[-1.0 / (r2 * c), 1.0 / c], &[-1.0 / l, -r1 / l]],
        1e-12,
        "A",
    );
    assert_matrix(&lin.io.b, &[&[0.0], &[1.0 / l]], 1e-12, "B");
    let trace: f64 = -1.0 / (r2 * c) - r1 / l;
    let determinant = r1 / (l * r2 * c) + 1.0 / (l * c);
    let discriminant = Complex::new(trace * trace - 4.0 * determinant, 0.0).sqrt();
    let roots = [(trace + discriminant) / 2.0, (trace - discriminant) / 2.0];
    for (found, want) in lin.eigenvalues().iter().zip(roots) {
        assert!(
            (found.value - want).norm() <= 1e-12 * want.norm(),
            "{found:?} want {want}"
        );
    }
}

/// The torque converter's steady state at a speed ratio, from the characteristic.
fn steady(system: &mut dyn HybridSystem, ratio: f64) -> (usize, Vec<f64>, Vec<f64>) {
    let spec = model("torque_converter").characteristic.unwrap();
    let map = characteristic(system, &spec, spec.input_speed, &[ratio]).unwrap();
    let point = &map.points[0];
    (
        point.steady.mode,
        point.steady.state.clone(),
        point.steady.inputs.clone(),
    )
}

/// ∂q̇/∂q and ∂q̇/∂u of the generated simulator by central differences.
fn differences(mode: usize, q: &[f64], u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut generated = torque_converter::Simulator::default();
    let n = q.len();
    let mut rate = |q: &[f64], u: &[f64]| {
        let mut qdot = vec![0.0; n];
        generated.rate(mode, 0.0, q, u, &mut qdot).unwrap();
        qdot
    };
    let mut column = |x: &[f64], j: usize, of_input: bool| {
        let (mut up, mut down) = (x.to_vec(), x.to_vec());
        let h = f64::EPSILON.cbrt() * x[j].abs().max(1.0);
        up[j] += h;
        down[j] -= h;
        let (a, b) = if of_input {
            (rate(q, &up), rate(q, &down))
        } else {
            (rate(&up, u), rate(&down, u))
        };
        a.iter()
            .zip(&b)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect::<Vec<f64>>()
    };
    let a = DMatrix::from_fn(n, n, |_, _| 0.0);
    let mut a = a;
    for j in 0..n {
        a.set_column(j, &nalgebra::DVector::from_vec(column(q, j, false)));
    }
    let mut b = DMatrix::zeros(n, u.len());
    for j in 0..u.len() {
        b.set_column(j, &nalgebra::DVector::from_vec(column(u, j, true)));
    }
    (a, b)
}

fn relative_gap(found: &DMatrix<f64>, want: &DMatrix<f64>) -> f64 {
    (found - want).abs().max() / want.abs().max()
}

#[test]
fn the_converters_exact_model_equals_differences_of_its_generated_code() {
    let mut system = with_io("torque_converter");
    for ratio in [0.0, 0.5, 0.8] {
        let (mode, q, u) = steady(&mut system, ratio);
        let lin = linearize(&mut system, mode, 0.0, &q, &u, &Limits::default()).unwrap();
        let (a, b) = differences(mode, &q, &u);
        let (gap_a, gap_b) = (relative_gap(lin.a(), &a), relative_gap(&lin.io.b, &b));
        assert!(
            gap_a < 1e-6 && gap_b < 1e-6,
            "ratio {ratio} ({}): A {gap_a:e}, B {gap_b:e}",
            lin.mode
        );
        let locked = lin.mode.contains("22=locked");
        assert_eq!(locked, ratio < 0.745, "ratio {ratio}: mode {}", lin.mode);
    }
}

#[test]
fn the_linear_model_predicts_a_small_step_of_the_nonlinear_one() {
    let mut system = with_io("torque_converter");
    let (mode, q, u) = steady(&mut system, 0.5);
    let lin = linearize(&mut system, mode, 0.0, &q, &u, &Limits::default()).unwrap();
    let (step, duration): (f64, f64) = (1.0, 0.05);
    // The linear response to a 1 N·m pump-torque step: δq' = A δq + B δu, RK4.
    let pump = lin.inputs.iter().position(|n| n == "pump_torque").unwrap();
    let mut du = nalgebra::DVector::zeros(u.len());
    du[pump] = step;
    let forcing = &lin.io.b * du;
    let mut dq = nalgebra::DVector::zeros(q.len());
    let h: f64 = 1e-5;
    for _ in 0..(duration / h).round() as usize {
        let f = |x: &nalgebra::DVector<f64>| lin.a() * x + &forcing;
        let k1 = f(&dq);
        let k2 = f(&(&dq + &k1 * (h / 2.0)));
        let k3 = f(&(&dq + &k2 * (h / 2.0)));
        let k4 = f(&(&dq + &k3 * h));
        dq += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    // The nonlinear model from the same steady state with the step applied.
    let mut overrides = Overrides::new()
        .t_end(duration)
        .tolerances(1e-12, 1e-12)
        .parameter("rho", parameter(&system, "rho"));
    for (name, value) in lin.states.iter().zip(&q) {
        overrides = overrides.initial(name, *value);
    }
    for (k, name) in lin.inputs.iter().enumerate() {
        let value = u[k] + if k == pump { step } else { 0.0 };
        overrides = overrides.input_fn(name, move |_| value);
    }
    let mut simulation = Simulation::new(
        torque_converter::Simulator::default(),
        model("torque_converter"),
    );
    let run = simulation.run_with("paper-forward", &overrides).unwrap();
    let size = dq.amax();
    for (k, name) in lin.states.iter().enumerate() {
        let nonlinear = run.final_value(name).unwrap() - q[k];
        assert!(
            (nonlinear - dq[k]).abs() <= 0.01 * size,
            "{name}: nonlinear {nonlinear:e}, linear {:e} (response size {size:e})",
            dq[k]
        );
    }
    assert!(size > 0.0);
}

/// The driveline five seconds into its launch (stator locked, accelerating at full
/// throttle). Its slowest mode is the vehicle, reflected onto the turbine, against the
/// converter. With the fluid's own dynamics taken as instantaneous, the converter is
/// its steady map: both torques are ω_p² g(ω_t/ω_p) (every steady term is quadratic in
/// the speeds and the flow), g from the torque converter's characteristic. Two inertias
/// are left, the engine and pump (Je + Ip) and the turbine with the vehicle reflected
/// through the gear and final drive (It + (Jw + r_w² m_v)/(i_g i_fd)²), driven by the
/// engine torque (slope −2 k_T (ω_p − ω_T) − c_e) and loaded by the drag (slope
/// ρ CdA v (r_w/(i_g i_fd))²); the slower eigenvalue of that 2 × 2 system is the
/// closed-form estimate of the full model's slowest.
#[test]
fn the_drivelines_slowest_mode_is_the_vehicle_against_the_converter() {
    let mut system = with_io("driveline");
    let driveline = model("driveline");
    let mut plan = graphsim_core::sim::plan(&driveline, "launch", &system).unwrap();
    plan.t_end = 5.0;
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let trajectory = graphsim_core::sim::simulate(&mut system, &plan.setup(&inputs)).unwrap();
    let last = trajectory.last();
    let names = system.output_names().to_vec();
    let at = |name: &str| last.outputs[names.iter().position(|n| n == name).unwrap()];
    let states: Vec<String> = system.modes()[last.mode]
        .states
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let q: Vec<f64> = states.iter().map(|s| at(s)).collect();
    let mut u = vec![0.0; system.input_names().len()];
    plan.inputs.evaluate(last.t, &mut u);
    let lin = linearize(&mut system, last.mode, last.t, &q, &u, &Limits::default()).unwrap();
    assert!(lin.mode.contains("22=locked"), "{}", lin.mode);
    let slowest = lin.eigenvalues()[0].value;
    assert_eq!(slowest.im, 0.0);

    let p = |name: &str| parameter(&system, name);
    let (wp, wt) = (at("omega_p"), at("omega_t"));
    let throttle = u[system
        .input_names()
        .iter()
        .position(|n| n == "throttle")
        .unwrap()];
    let ratio = wt / wp;
    let h = 1e-4;
    let mut converter = torque_converter::Simulator::default();
    let spec = model("torque_converter").characteristic.unwrap();
    let map = characteristic(
        &mut converter,
        &spec,
        spec.input_speed,
        &[ratio - h, ratio, ratio + h],
    )
    .unwrap();
    assert_eq!(map.points.len(), 3);
    let speed2 = map.input_speed * map.input_speed;
    // ∂/∂ω_p and ∂/∂ω_t of ω_p² g(ω_t/ω_p), g(r) = torque(r)/speed² of the map.
    let partials = |torque: fn(&graphsim_core::sim::CharacteristicPoint) -> f64| {
        let g: Vec<f64> = map.points.iter().map(|pt| torque(pt) / speed2).collect();
        let slope = (g[2] - g[0]) / (2.0 * h);
        (2.0 * wp * g[1] - wt * slope, wp * slope)
    };
    let (pump_by_wp, pump_by_wt) = partials(|pt| pt.input_torque);
    let (turbine_by_wp, turbine_by_wt) = partials(|pt| pt.output_torque);
    let n = p("i_g") * p("i_fd");
    let engine_inertia = p("Je") + p("Ip");
    let turbine_inertia = p("It") + (p("Jw") + p("r_w").powi(2) * p("m_v")) / (n * n);
    let engine_slope = -2.0 * p("k_T") * throttle * (wp - p("omega_T")) - p("c_e");
    let v = wt * p("r_w") / n;
    let drag_slope = p("rho_air") * p("CdA") * v * (p("r_w") / n).powi(2);
    // J_p ω_p' = T_e − τ_in(ω_p, ω_t), J_t ω_t' = −τ_out(ω_p, ω_t) − load(ω_t).
    let two = DMatrix::from_row_slice(
        2,
        2,
        &[
            (engine_slope - pump_by_wp) / engine_inertia,
            -pump_by_wt / engine_inertia,
            -turbine_by_wp / turbine_inertia,
            (-turbine_by_wt - drag_slope) / turbine_inertia,
        ],
    );
    let estimate = two
        .complex_eigenvalues()
        .iter()
        .map(|e| e.re)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (slowest.re - estimate).abs() <= 0.05 * estimate.abs(),
        "slowest eigenvalue {} against the two-inertia estimate {estimate}",
        slowest.re
    );
}
