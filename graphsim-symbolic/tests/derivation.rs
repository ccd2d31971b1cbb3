//! The derived equations against the paper's (spec section 3), against hand-derived
//! ones for Fig. 2 and the RLC network, and against the laws they must obey.

use graphsim_core::equations::{Equations, ModeEquations};
use graphsim_core::{Graph, check, read_model_file};
use nalgebra::{DMatrix, DVector};
use std::path::Path;

fn graph(name: &str) -> Graph {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(format!("{name}.toml"));
    let loaded = read_model_file(&path);
    assert!(loaded.diagnostics.is_empty(), "{:?}", loaded.diagnostics);
    let report = check(loaded.model.as_ref().unwrap());
    assert!(report.is_ok(), "{}", report.diagnostics_text());
    report.graph.unwrap()
}

fn equations(name: &str) -> Equations {
    graphsim_symbolic::derive(&graph(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A small deterministic generator, so that failures reproduce.
struct Random(u64);
impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn assert_close(got: &[f64], want: &[f64], relative: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= relative * w.abs().max(1e-300),
            "{what}[{i}]: got {g}, want {w} (relative error {:e})",
            ((g - w) / w).abs()
        );
    }
}

/// The torque converter as the spec writes it: M q̇ + G q + ξ − Ψ = 0, written by hand
/// from spec section 2 and 3, independent of graphsim.
mod spec {
    pub struct P {
        pub rho: f64,
        pub ip: f64,
        pub it: f64,
        pub is: f64,
        pub rp: f64,
        pub rt: f64,
        pub rs: f64,
        pub sp: f64,
        pub st: f64,
        pub ss: f64,
        pub a: [f64; 3],
        pub b: [f64; 3],
        pub cf: f64,
        pub csh: f64,
        pub l: f64,
        pub area: f64,
    }

    pub fn paper() -> P {
        let r = f64::to_radians;
        P {
            rho: 840.0,
            ip: 0.106,
            it: 0.89,
            is: 0.05,
            rp: 0.115,
            rt: 0.068,
            rs: 0.088,
            sp: 0.0003,
            st: 0.001,
            ss: 0.001,
            a: [r(0.0), r(-58.0), r(65.0)],
            b: [r(-16.0), r(48.0), r(-30.0)],
            cf: 0.2,
            csh: 1.0,
            l: 0.8,
            area: 0.01,
        }
    }

    /// (g_p, g_t, g_s, P_L) at (ω_p, ω_t, ω_s, Q).
    pub fn coefficients(p: &P, w: [f64; 3], q: f64) -> ([f64; 3], f64) {
        let v = q / p.area;
        let [wp, wt, ws] = w;
        let (ta, tb) = (p.a.map(f64::tan), p.b.map(f64::tan));
        let sgn = q.signum();
        let half = 0.5 * p.rho;
        if q >= 0.0 {
            let g = [
                p.rho
                    * (p.rp.powi(2) * wp + p.rp * v * ta[0] - p.rs.powi(2) * ws - p.rs * v * ta[2]),
                p.rho
                    * (p.rt.powi(2) * wt + p.rt * v * ta[1] - p.rp.powi(2) * wp - p.rp * v * ta[0]),
                p.rho
                    * (p.rs.powi(2) * ws + p.rs * v * ta[2] - p.rt.powi(2) * wt - p.rt * v * ta[1]),
            ];
            let friction: f64 = ta
                .iter()
                .map(|t| sgn * half * p.cf * v * v * (1.0 + t * t))
                .sum();
            let shock = sgn
                * half
                * p.csh
                * ((p.rs * (ws - wp) + v * (ta[2] - tb[0])).powi(2)
                    + (p.rp * (wp - wt) + v * (ta[0] - tb[1])).powi(2)
                    + (p.rt * (wt - ws) + v * (ta[1] - tb[2])).powi(2));
            (g, friction + shock)
        } else {
            let g = [
                p.rho
                    * (p.rp.powi(2) * wt + p.rp * v * tb[1] - p.rs.powi(2) * wp - p.rs * v * tb[0]),
                p.rho
                    * (p.rt.powi(2) * ws + p.rt * v * tb[2] - p.rp.powi(2) * wt - p.rp * v * tb[1]),
                p.rho
                    * (p.rs.powi(2) * wp + p.rs * v * tb[0] - p.rt.powi(2) * ws - p.rt * v * tb[2]),
            ];
            let friction: f64 = tb
                .iter()
                .map(|t| sgn * half * p.cf * v * v * (1.0 + t * t))
                .sum();
            let shock = sgn
                * half
                * p.csh
                * ((p.rp * (wt - wp) + v * (tb[1] - ta[0])).powi(2)
                    + (p.rt * (ws - wt) + v * (tb[2] - ta[1])).powi(2)
                    + (p.rs * (wp - ws) + v * (tb[0] - ta[2])).powi(2));
            (g, friction + shock)
        }
    }

    pub fn mass(p: &P) -> [[f64; 4]; 4] {
        [
            [p.ip, 0.0, 0.0, p.rho * p.sp],
            [0.0, p.it, 0.0, p.rho * p.st],
            [0.0, 0.0, p.is, p.rho * p.ss],
            [
                p.rho * p.sp,
                p.rho * p.st,
                p.rho * p.ss,
                p.rho * p.l / p.area,
            ],
        ]
    }

    /// f = Ψ − G q − ξ with τ_s = 0 (stator free).
    pub fn rhs_free(p: &P, w: [f64; 3], q: f64, tau: [f64; 2]) -> [f64; 4] {
        let (g, pl) = coefficients(p, w, q);
        [
            tau[0] - g[0] * q,
            tau[1] - g[1] * q,
            -g[2] * q,
            g[0] * w[0] + g[1] * w[1] + g[2] * w[2] - pl,
        ]
    }
}

/// The spec's M is symmetric positive definite: Cholesky (see `solve_mass`).
fn solve(m: DMatrix<f64>, f: DVector<f64>) -> Vec<f64> {
    m.cholesky()
        .expect("positive definite")
        .solve(&f)
        .iter()
        .copied()
        .collect()
}

#[test]
fn torque_converter_free_stator_modes_are_the_papers() {
    let eq = equations("torque_converter");
    let p = spec::paper();
    let params = eq.parameter_values();
    for flow in ["forward", "backward"] {
        let mode = eq.mode_with(&[("22", "free"), ("flow", flow)]).unwrap();
        let names: Vec<&str> = mode.states.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["omega_p", "omega_t", "omega_s", "Q"]);
        // The paper's mass matrix, symbol for symbol.
        assert_eq!(
            mode.mass_matrix.dense(),
            [
                ["Ip", "0", "0", "rho*Sp"],
                ["0", "It", "0", "rho*St"],
                ["0", "0", "Is", "rho*Ss"],
                ["rho*Sp", "rho*St", "rho*Ss", "rho*L/A"],
            ]
        );
        let mut rng = Random(if flow == "forward" { 1 } else { 2 });
        for _ in 0..200 {
            let w = [
                rng.between(50.0, 800.0),
                rng.between(0.0, 700.0),
                rng.between(-50.0, 300.0),
            ];
            let q = rng.between(0.005, 0.2) * if flow == "forward" { 1.0 } else { -1.0 };
            let tau = [rng.between(-100.0, 500.0), rng.between(-500.0, 200.0)];
            let t = rng.between(0.0, 10.0);
            let state = [w[0], w[1], w[2], q];
            let (m, _) = mode.mass_and_rhs(t, &state, &tau, &params);
            let want_m: Vec<f64> = spec::mass(&p).iter().flatten().copied().collect();
            assert_close(&m, &want_m, 1e-15, "M");
            let got = mode.state_derivative(t, &state, &tau, &params).unwrap();
            let m = DMatrix::from_row_slice(4, 4, &want_m);
            let want = solve(m, DVector::from_row_slice(&spec::rhs_free(&p, w, q, tau)));
            assert_close(&got, &want, 1e-12, &format!("q' ({flow})"));
        }
    }
}

#[test]
fn torque_converter_locked_stator_modes_are_the_papers() {
    let eq = equations("torque_converter");
    let p = spec::paper();
    let params = eq.parameter_values();
    for flow in ["forward", "backward"] {
        let mode = eq.mode_with(&[("22", "locked"), ("flow", flow)]).unwrap();
        let names: Vec<&str> = mode.states.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            ["omega_p", "omega_t", "Q"],
            "a locked clutch removes omega_s"
        );
        assert_eq!(mode.fixed.len(), 1);
        assert_eq!(
            (mode.fixed[0].0.name.as_str(), mode.fixed[0].1.as_str()),
            ("omega_s", "0")
        );
        assert_eq!(
            mode.mass_matrix.dense(),
            [
                ["Ip", "0", "rho*Sp"],
                ["0", "It", "rho*St"],
                ["rho*Sp", "rho*St", "rho*L/A"]
            ]
        );
        let tau_s = mode.outputs.iter().position(|o| o.name == "tau_s").unwrap();
        let mut rng = Random(if flow == "forward" { 3 } else { 4 });
        for _ in 0..200 {
            let w = [rng.between(50.0, 800.0), rng.between(0.0, 700.0), 0.0];
            let q = rng.between(0.005, 0.2) * if flow == "forward" { 1.0 } else { -1.0 };
            let tau = [rng.between(-100.0, 500.0), rng.between(-500.0, 200.0)];
            let state = [w[0], w[1], q];
            let got = mode.state_derivative(0.0, &state, &tau, &params).unwrap();
            // Rows and columns 1, 2, 4 of the free system with ω_s ≡ 0.
            let full = spec::mass(&p);
            let keep = [0, 1, 3];
            let m = DMatrix::from_fn(3, 3, |r, c| full[keep[r]][keep[c]]);
            let f = spec::rhs_free(&p, w, q, tau);
            let want = solve(m, DVector::from_fn(3, |r, _| f[keep[r]]));
            assert_close(&got, &want, 1e-12, &format!("q' locked ({flow})"));
            // The reaction the clutch carries: τ_s = ρ S_s Q̇ + g_s Q.
            let (g, _) = spec::coefficients(&p, w, q);
            let reaction = p.rho * p.ss * want[2] + g[2] * q;
            let mut input = Vec::new();
            mode.layout
                .assemble(0.0, &state, &got, &tau, &params, &mut input);
            let outputs = mode.tapes.outputs.evaluate_alloc(&input);
            let scale = (p.rho * p.ss * want[2]).abs() + (g[2] * q).abs();
            assert!(
                (outputs[tau_s] - reaction).abs() <= 1e-11 * scale,
                "tau_s {} vs {reaction}",
                outputs[tau_s]
            );
        }
    }
}

#[test]
fn torque_converter_guards_switch_the_right_way() {
    let eq = equations("torque_converter");
    let guard = |mode: &ModeEquations, element: &str| {
        mode.guards
            .iter()
            .find(|g| g.element == element)
            .unwrap()
            .clone()
    };
    let locked = eq
        .mode_with(&[("22", "locked"), ("flow", "forward")])
        .unwrap();
    let free = eq
        .mode_with(&[("22", "free"), ("flow", "forward")])
        .unwrap();
    let backward = eq
        .mode_with(&[("22", "free"), ("flow", "backward")])
        .unwrap();
    use graphsim_core::equations::Direction::*;
    assert_eq!(
        (
            guard(locked, "22").to.as_str(),
            guard(locked, "22").direction
        ),
        ("free", Falling)
    );
    assert_eq!(
        (guard(free, "22").to.as_str(), guard(free, "22").direction),
        ("locked", Rising)
    );
    assert_eq!(guard(free, "22").expression, "-omega_s");
    assert_eq!(
        (
            guard(free, "flow").to.as_str(),
            guard(free, "flow").direction
        ),
        ("backward", Falling)
    );
    assert_eq!(
        (
            guard(backward, "flow").to.as_str(),
            guard(backward, "flow").direction
        ),
        ("forward", Rising)
    );
    assert_eq!(guard(free, "flow").expression, "Q");
}

#[test]
fn fig2_equations_are_the_hand_derived_ones() {
    let eq = equations("rotational_msd");
    assert_eq!(eq.modes.len(), 1);
    let mode = &eq.modes[0];
    let names: Vec<&str> = mode.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["omega", "tau_k"]);
    assert_eq!(mode.mass_matrix.dense(), [["I", "0"], ["0", "1"]]);
    // I ω̇ = F − c ω − τ_k,  τ̇_k = k ω.
    let params = eq.parameter_values();
    let (i, k, c) = (params[0], params[1], params[2]);
    let mut rng = Random(5);
    for _ in 0..100 {
        let (w, tk, f) = (
            rng.between(-5.0, 5.0),
            rng.between(-3.0, 3.0),
            rng.between(-2.0, 2.0),
        );
        let got = mode.state_derivative(0.0, &[w, tk], &[f], &params).unwrap();
        assert_close(&got, &[(f - c * w - tk) / i, k * w], 1e-14, "fig2");
    }
}

#[test]
fn rlc_equations_are_the_hand_derived_ones() {
    let eq = equations("rlc_network");
    let mode = &eq.modes[0];
    let names: Vec<&str> = mode.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["u_C", "i_L"]);
    let params = eq.parameter_values();
    let value = |n: &str| eq.parameters.iter().find(|p| p.name == n).unwrap().value;
    let (r1, l, c, r2) = (value("R1"), value("L"), value("C"), value("R2"));
    // C u̇_C = i_L − u_C/R2,  L i̇_L = V_s − R1 i_L − u_C.
    let mut rng = Random(6);
    for _ in 0..100 {
        let (u, i, vs) = (
            rng.between(-20.0, 20.0),
            rng.between(-2.0, 2.0),
            rng.between(-15.0, 15.0),
        );
        let got = mode.state_derivative(0.0, &[u, i], &[vs], &params).unwrap();
        assert_close(
            &got,
            &[(i - u / r2) / c, (vs - r1 * i - u) / l],
            1e-13,
            "rlc",
        );
    }
}

/// Σ across·through over every edge, evaluated from the derived outputs, vanishes in
/// every mode of every model: Tellegen's theorem on the derived equations.
#[test]
fn tellegen_holds_in_every_mode_of_every_model() {
    for name in ["torque_converter", "rotational_msd", "rlc_network"] {
        let g = graph(name);
        let eq = graphsim_symbolic::derive_with(
            &g,
            graphsim_symbolic::Options::default().with_all_edge_variables(),
        )
        .unwrap();
        let params = eq.parameter_values();
        let mut rng = Random(7);
        for mode in &eq.modes {
            for _ in 0..20 {
                let mut q: Vec<f64> = (0..mode.states.len())
                    .map(|_| rng.between(0.2, 3.0))
                    .collect();
                if let Some(i) = mode.state_index("Q") {
                    q[i] = rng.between(0.01, 0.2)
                        * if mode.element_mode("flow") == Some("backward") {
                            -1.0
                        } else {
                            1.0
                        };
                }
                let u: Vec<f64> = (0..eq.inputs.len())
                    .map(|_| rng.between(-5.0, 5.0))
                    .collect();
                let qdot = mode.state_derivative(0.3, &q, &u, &params).unwrap();
                let mut input = Vec::new();
                mode.layout
                    .assemble(0.3, &q, &qdot, &u, &params, &mut input);
                let out = mode.tapes.outputs.evaluate_alloc(&input);
                let value = |n: &str| {
                    out[mode
                        .outputs
                        .iter()
                        .position(|o| o.name == n)
                        .unwrap_or_else(|| panic!("{n}"))]
                };
                let (mut sum, mut scale) = (0.0, 0.0);
                for e in 0..g.model().edges.len() {
                    let term = value(&g.edge_variable_name(e, graphsim_core::VariableKind::Across))
                        * value(&g.edge_variable_name(e, graphsim_core::VariableKind::Through));
                    sum += term;
                    scale += term.abs();
                }
                assert!(
                    sum.abs() <= 1e-12 * scale.max(1e-300),
                    "{name} {}: Σ = {sum} of {scale}",
                    mode.name
                );
            }
        }
    }
}

/// The Jacobian ∂f/∂q and the sensitivities ∂f/∂p, ∂(M q̇)/∂p against central differences.
/// A random state of a torque converter mode (its flow's sign as the mode has it) and a
/// random rate.
fn operating_point(mode: &ModeEquations, rng: &mut Random) -> (Vec<f64>, Vec<f64>) {
    let n = mode.states.len();
    let sign = if mode.element_mode("flow") == Some("backward") {
        -1.0
    } else {
        1.0
    };
    let mut q: Vec<f64> = (0..n).map(|_| rng.between(100.0, 600.0)).collect();
    q[n - 1] = sign * rng.between(0.02, 0.15);
    let qdot = (0..n).map(|_| rng.between(-50.0, 50.0)).collect();
    (q, qdot)
}

#[test]
fn derivatives_match_finite_differences() {
    let eq = equations("torque_converter");
    let params = eq.parameter_values();
    let mut rng = Random(8);
    for mode in &eq.modes {
        let n = mode.states.len();
        let (q, qdot) = operating_point(mode, &mut rng);
        let u = [300.0, -400.0];
        let mut input = Vec::new();
        mode.layout
            .assemble(1.0, &q, &qdot, &u, &params, &mut input);
        let jac_entries = mode.tapes.jacobian.evaluate_alloc(&input);
        let mut jac = vec![0.0; n * n];
        mode.jacobian
            .scatter(&jac_entries[..mode.jacobian.entries.len()], &mut jac);
        let f_at = |q: &[f64], p: &[f64]| mode.mass_and_rhs(1.0, q, &u, p);
        for j in 0..n {
            let h = 1e-6 * q[j].abs().max(1e-3);
            let (mut up, mut down) = (q.clone(), q.clone());
            up[j] += h;
            down[j] -= h;
            let ((_, fu), (_, fd)) = (f_at(&up, &params), f_at(&down, &params));
            for i in 0..n {
                let fd_value = (fu[i] - fd[i]) / (2.0 * h);
                let analytic = jac[i * n + j];
                assert!(
                    (analytic - fd_value).abs()
                        <= 1e-6 * analytic.abs().max(fd_value.abs()).max(1e-6),
                    "{}: df{i}/dq{j} = {analytic}, finite difference {fd_value}",
                    mode.name
                );
            }
        }
        let sens = mode.tapes.sensitivity.evaluate_alloc(&input);
        assert_eq!(sens.len(), 2 * n * mode.sensitivities.len());
        for (k, s) in mode.sensitivities.iter().enumerate() {
            let pi = eq
                .parameters
                .iter()
                .position(|p| p.name == s.parameter)
                .unwrap();
            let h = 1e-5 * params[pi].abs().max(1e-3);
            let (mut up, mut down) = (params.clone(), params.clone());
            up[pi] += h;
            down[pi] -= h;
            let ((mu, fu), (md, fd)) = (f_at(&q, &up), f_at(&q, &down));
            for i in 0..n {
                let dfi = (fu[i] - fd[i]) / (2.0 * h);
                let dmv: f64 = (0..n)
                    .map(|j| (mu[i * n + j] - md[i * n + j]) / (2.0 * h) * qdot[j])
                    .sum();
                let (a_f, a_m) = (sens[k * 2 * n + i], sens[k * 2 * n + n + i]);
                for (what, a, b) in [("df", a_f, dfi), ("d(Mv)", a_m, dmv)] {
                    assert!(
                        (a - b).abs() <= 1e-5 * a.abs().max(b.abs()).max(1e-8),
                        "{} {what}/d{}[{i}] = {a}, finite difference {b}",
                        mode.name,
                        s.parameter
                    );
                }
            }
        }
    }
}

#[test]
fn derivations_from_parallel_threads_all_succeed_and_agree() {
    let g = graph("torque_converter");
    let handles: Vec<_> = (0..6)
        .map(|_| {
            let g = g.clone();
            std::thread::spawn(move || graphsim_symbolic::derive(&g).map(|e| serde_json_like(&e)))
        })
        .collect();
    let results: Vec<String> = handles
        .into_iter()
        .map(|h| h.join().expect("no panic").expect("derives"))
        .collect();
    assert!(
        results.windows(2).all(|w| w[0] == w[1]),
        "every thread derives the same equations"
    );
}

/// A stable text form of the equations for comparing runs.
fn serde_json_like(e: &Equations) -> String {
    format!(
        "{:?}",
        e.modes
            .iter()
            .map(|m| (&m.name, &m.mass_matrix, &m.rhs, &m.outputs, &m.tapes))
            .collect::<Vec<_>>()
    )
}

/// The spec's right-hand sides in graphsim's expression syntax, written by hand from
/// spec sections 2 and 3, for one flow direction (`omega_s` as given: "0" when locked).
fn spec_rhs_text(forward: bool, omega_s: &str) -> [String; 4] {
    let v = "(Q/A)";
    let (wp, wt, ws) = ("omega_p", "omega_t", omega_s);
    let (g_p, g_t, g_s, losses);
    if forward {
        g_p = format!("rho*(Rp^2*{wp} + Rp*{v}*tan(alpha_p) - Rs^2*({ws}) - Rs*{v}*tan(alpha_s))");
        g_t = format!("rho*(Rt^2*{wt} + Rt*{v}*tan(alpha_t) - Rp^2*{wp} - Rp*{v}*tan(alpha_p))");
        g_s = format!("rho*(Rs^2*({ws}) + Rs*{v}*tan(alpha_s) - Rt^2*{wt} - Rt*{v}*tan(alpha_t))");
        losses = format!(
            "0.5*rho*Cf*{v}^2*(3 + tan(alpha_p)^2 + tan(alpha_t)^2 + tan(alpha_s)^2) \
             + 0.5*rho*Csh*((Rs*(({ws}) - {wp}) + {v}*(tan(alpha_s) - tan(beta_p)))^2 \
             + (Rp*({wp} - {wt}) + {v}*(tan(alpha_p) - tan(beta_t)))^2 \
             + (Rt*({wt} - ({ws})) + {v}*(tan(alpha_t) - tan(beta_s)))^2)"
        );
    } else {
        g_p = format!("rho*(Rp^2*{wt} + Rp*{v}*tan(beta_t) - Rs^2*{wp} - Rs*{v}*tan(beta_p))");
        g_t = format!("rho*(Rt^2*({ws}) + Rt*{v}*tan(beta_s) - Rp^2*{wt} - Rp*{v}*tan(beta_t))");
        g_s = format!("rho*(Rs^2*{wp} + Rs*{v}*tan(beta_p) - Rt^2*({ws}) - Rt*{v}*tan(beta_s))");
        // sgn(Q) = −1 throughout backward flow.
        losses = format!(
            "-(0.5*rho*Cf*{v}^2*(3 + tan(beta_p)^2 + tan(beta_t)^2 + tan(beta_s)^2) \
             + 0.5*rho*Csh*((Rp*({wt} - {wp}) + {v}*(tan(beta_t) - tan(alpha_p)))^2 \
             + (Rt*(({ws}) - {wt}) + {v}*(tan(beta_s) - tan(alpha_t)))^2 \
             + (Rs*({wp} - ({ws})) + {v}*(tan(beta_p) - tan(alpha_s)))^2))"
        );
    }
    [
        format!("pump_torque - ({g_p})*Q"),
        format!("turbine_torque - ({g_t})*Q"),
        format!("-({g_s})*Q"),
        format!("({g_p})*{wp} + ({g_t})*{wt} + ({g_s})*({ws}) - ({losses})"),
    ]
}

#[test]
fn torque_converter_right_hand_sides_are_exactly_the_papers() {
    let eq = equations("torque_converter");
    for (clutch, flow) in [
        ("free", "forward"),
        ("free", "backward"),
        ("locked", "forward"),
        ("locked", "backward"),
    ] {
        let mode = eq.mode_with(&[("22", clutch), ("flow", flow)]).unwrap();
        let spec = spec_rhs_text(
            flow == "forward",
            if clutch == "free" { "omega_s" } else { "0" },
        );
        let rows: Vec<&String> = if clutch == "free" {
            spec.iter().collect()
        } else {
            vec![&spec[0], &spec[1], &spec[3]]
        };
        assert_eq!(mode.rhs.len(), rows.len());
        for (i, (derived, want)) in mode.rhs.iter().zip(rows).enumerate() {
            assert!(
                graphsim_symbolic::identical(derived, want).unwrap(),
                "{} row {i}:\n derived {derived}\n spec    {want}",
                mode.name
            );
        }
        // The derived text reads back as the same function (the printer loses nothing).
        for row in &mode.mass_matrix.dense() {
            for m in row {
                assert!(graphsim_symbolic::identical(m, m).unwrap());
            }
        }
    }
}

/// A loop of dampers where a loss's value names the force of the damper beside it:
/// each substitution used to repeat the last, and eight elements took minutes. By hand
/// (velocities x of t0…t3, across = x(from) − x(to)): the loss and e0 fix
/// x0 = −p2/(1 + p4); t2 splits e5 evenly, x2 = x1/2; so at t1
/// p1 v̇ = −(p2 + p1/2) x1 with x1 = v + x0, whatever t3's branch does.
#[test]
fn an_algebraic_loop_that_swells_derives_to_the_hand_derived_equation() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/models/damper_loop.toml");
    let loaded = read_model_file(&path);
    let report = check(loaded.model.as_ref().unwrap());
    let eq = graphsim_symbolic::derive(report.graph.as_ref().unwrap()).unwrap();
    let mode = &eq.modes[0];
    assert_eq!(mode.states.len(), 1);
    let params = eq.parameter_values();
    let value = |n: &str| eq.parameters.iter().find(|p| p.name == n).unwrap().value;
    let (p1, p2, p4) = (value("p1"), value("p2"), value("p4"));
    let mut rng = Random(7);
    for _ in 0..50 {
        let v = rng.between(-10.0, 10.0);
        let x1 = v - p2 / (1.0 + p4);
        let got = mode.state_derivative(0.0, &[v], &[], &params).unwrap();
        assert_close(&got, &[-(p2 + p1 / 2.0) * x1 / p1], 1e-12, "damper loop");
    }
}

/// The input and output Jacobians (derived on request, as for an FMU): each entry of
/// ∂f/∂u, ∂g/∂q, ∂g/∂q̇ and ∂g/∂u against a central difference of f or of the outputs g.
#[test]
fn io_jacobians_match_finite_differences() {
    assert!(
        equations("torque_converter")
            .modes
            .iter()
            .all(|m| m.io_jacobians.is_none()),
        "the default derivation has none"
    );
    let graph = graph("torque_converter");
    let options = graphsim_symbolic::Options::default().with_io_jacobians();
    let eq = graphsim_symbolic::derive_with(&graph, options).unwrap();
    let params = eq.parameter_values();
    let mut rng = Random(21);
    for mode in &eq.modes {
        let io = mode.io_jacobians.as_ref().expect("asked for");
        let (q, qdot) = operating_point(mode, &mut rng);
        let u = vec![rng.between(100.0, 400.0), rng.between(-500.0, -100.0)];
        let evaluate =
            |tape: &graphsim_core::equations::Tape, q: &[f64], qdot: &[f64], u: &[f64]| {
                let mut input = Vec::new();
                mode.layout.assemble(1.0, q, qdot, u, &params, &mut input);
                tape.evaluate_alloc(&input)
            };
        let entries = evaluate(&io.tape, &q, &qdot, &u);
        let p = mode.outputs.len();
        // Each block as a function of one argument vector: f of u, g of q, q̇ and u.
        type Of<'a> = Box<dyn Fn(&[f64]) -> Vec<f64> + 'a>;
        let blocks: [(&str, Vec<f64>, Of); 4] = [
            (
                "df/du",
                u.clone(),
                Box::new(|u: &[f64]| mode.mass_and_rhs(1.0, &q, u, &params).1),
            ),
            (
                "dg/dq",
                q.clone(),
                Box::new(|x: &[f64]| evaluate(&mode.tapes.outputs, x, &qdot, &u)[..p].to_vec()),
            ),
            (
                "dg/dq'",
                qdot.clone(),
                Box::new(|v: &[f64]| evaluate(&mode.tapes.outputs, &q, v, &u)[..p].to_vec()),
            ),
            (
                "dg/du",
                u.clone(),
                Box::new(|w: &[f64]| evaluate(&mode.tapes.outputs, &q, &qdot, w)[..p].to_vec()),
            ),
        ];
        let mut at = 0;
        for ((what, point, of), matrix) in blocks.iter().zip(io.matrices()) {
            let mut dense = vec![0.0; matrix.rows * matrix.columns];
            for (e, value) in matrix.entries.iter().zip(&entries[at..]) {
                dense[e.row * matrix.columns + e.column] = *value;
            }
            at += matrix.entries.len();
            for j in 0..matrix.columns {
                let h = 1e-6 * point[j].abs().max(1e-3);
                let (mut up, mut down) = (point.clone(), point.clone());
                up[j] += h;
                down[j] -= h;
                let (a, b) = (of(&up), of(&down));
                for i in 0..matrix.rows {
                    let difference = (a[i] - b[i]) / (2.0 * h);
                    let analytic = dense[i * matrix.columns + j];
                    assert!(
                        (analytic - difference).abs()
                            <= 1e-6 * analytic.abs().max(difference.abs()).max(1e-6),
                        "{}: {what}[{i}][{j}] = {analytic}, finite difference {difference}",
                        mode.name
                    );
                }
            }
        }
        assert_eq!(at, entries.len(), "{}: every entry read", mode.name);
        let k = eq.modes.iter().position(|m| m.name == mode.name).unwrap();
        let mut system = graphsim_core::sim::InterpretedSystem::new(eq.clone()).unwrap();
        let mut through_the_runtime = vec![0.0; entries.len()];
        graphsim_core::sim::HybridSystem::io_jacobians(&mut system)
            .expect("the interpreter offers what the IR has")
            .io_jacobians(k, 1.0, &q, &qdot, &u, &mut through_the_runtime)
            .unwrap();
        assert_eq!(
            through_the_runtime, entries,
            "{}: the interpreter's",
            mode.name
        );
    }
}

/// A derivation without sensitivities (what `graphsim simulate` asks for) has the same
/// equations in every other respect, and its interpreted system refuses a sensitivity
/// analysis instead of running one of zeros.
#[test]
fn a_derivation_without_sensitivities_differs_only_in_them() {
    let graph = graph("torque_converter");
    let full = graphsim_symbolic::derive(&graph).unwrap();
    let options = graphsim_symbolic::Options::default().without_sensitivities();
    let lean = graphsim_symbolic::derive_with(&graph, options).unwrap();
    assert!(full.sensitivities_derived && !lean.sensitivities_derived);
    assert!(full.modes.iter().all(|m| !m.sensitivities.is_empty()));
    for (f, l) in full.modes.iter().zip(&lean.modes) {
        assert!(l.sensitivities.is_empty(), "{}", l.name);
        assert_eq!(l.tapes.sensitivity.outputs, 0, "{}", l.name);
        let mut without = f.clone();
        without.sensitivities.clear();
        without.tapes.sensitivity = l.tapes.sensitivity.clone();
        assert_eq!(
            &without, l,
            "{}: all but the sensitivities the same",
            l.name
        );
    }
    lean.check_consistency().unwrap();
    let mut system = graphsim_core::sim::InterpretedSystem::new(lean).unwrap();
    assert!(graphsim_core::sim::HybridSystem::sensitivities(&mut system).is_none());
    let mut system = graphsim_core::sim::InterpretedSystem::new(full.clone()).unwrap();
    assert!(graphsim_core::sim::HybridSystem::sensitivities(&mut system).is_some());
    // Equations that say they have none but list some do not fit together.
    let mut contradictory = full;
    contradictory.sensitivities_derived = false;
    assert!(contradictory.check_consistency().is_err());
}
