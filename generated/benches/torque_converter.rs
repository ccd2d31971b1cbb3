//! The torque converter, side by side in one run: the generated right-hand side against
//! the spec's equations written by hand and against the interpreted IR; the whole
//! paper-forward simulation, generated against interpreted; derivation plus code
//! generation. After criterion's own report it prints the ratios of the medians.
//!
//! `cargo fetch && unshare -n -- cargo bench -p graphsim-generated --bench torque_converter --offline`

use criterion::{BenchmarkId, Criterion};
use graphsim_core::sim::{
    HybridSystem, InterpretedSystem, cholesky_factor, cholesky_substitute, plan, simulate,
};
use graphsim_generated::{builtin_model, parse_builtin, torque_converter};
use std::hint::black_box;

#[path = "../../benches/support.rs"]
mod support;
use support::median;

/// The spec's section 3 for a free stator and forward flow, written by hand the way a
/// careful engineer would: parameter-only values computed once (M, a matrix of the
/// parameters alone, factored once), then M q̇ = Ψ − G q − ξ solved with the same
/// fixed-size Cholesky substitution the generated code uses.
struct HandWritten {
    rho: f64,
    inv_a: f64,
    rp: f64,
    rt: f64,
    rs: f64,
    tan_alpha: [f64; 3],
    friction: [f64; 3],
    shock_angle: [f64; 3],
    half_rho_csh: f64,
    mass_factor: [[f64; 4]; 4],
    mass_factored: bool,
}

impl HandWritten {
    fn new(p: &torque_converter::Params) -> HandWritten {
        // M is the parameters' alone: factored once, as the generated code does.
        let (rho_sp, rho_st, rho_ss) = (p.rho * p.Sp, p.rho * p.St, p.rho * p.Ss);
        let mut mass_factor = [
            [p.Ip, 0.0, 0.0, rho_sp],
            [0.0, p.It, 0.0, rho_st],
            [0.0, 0.0, p.Is, rho_ss],
            [rho_sp, rho_st, rho_ss, p.rho * p.L / p.A],
        ];
        let mass_factored = cholesky_factor(&mut mass_factor).is_ok();
        let tan_alpha = [p.alpha_p.tan(), p.alpha_t.tan(), p.alpha_s.tan()];
        let tan_beta = [p.beta_p.tan(), p.beta_t.tan(), p.beta_s.tan()];
        HandWritten {
            rho: p.rho,
            inv_a: 1.0 / p.A,
            rp: p.Rp,
            rt: p.Rt,
            rs: p.Rs,
            tan_alpha,
            // ½ρC_f(1 + tan²α_k): friction drop over v², per element.
            friction: tan_alpha.map(|t| 0.5 * p.rho * p.Cf * (1.0 + t * t)),
            // Inlet incidence: pump (from the stator), turbine (from the pump), stator (from the turbine).
            shock_angle: [
                tan_alpha[2] - tan_beta[0],
                tan_alpha[0] - tan_beta[1],
                tan_alpha[1] - tan_beta[2],
            ],
            half_rho_csh: 0.5 * p.rho * p.Csh,
            mass_factor,
            mass_factored,
        }
    }

    /// q = (ω_p, ω_t, ω_s, Q), u = (τ_p, τ_t).
    fn rate(&self, q: &[f64; 4], u: &[f64; 2], qdot: &mut [f64; 4]) -> bool {
        let [wp, wt, ws, flow] = *q;
        let v = flow * self.inv_a;
        let (rp2, rt2, rs2) = (self.rp * self.rp, self.rt * self.rt, self.rs * self.rs);
        let [ta_p, ta_t, ta_s] = self.tan_alpha;
        let g_p = self.rho * (rp2 * wp + self.rp * v * ta_p - rs2 * ws - self.rs * v * ta_s);
        let g_t = self.rho * (rt2 * wt + self.rt * v * ta_t - rp2 * wp - self.rp * v * ta_p);
        let g_s = self.rho * (rs2 * ws + self.rs * v * ta_s - rt2 * wt - self.rt * v * ta_t);
        let v2 = v * v;
        let friction = (self.friction[0] + self.friction[1] + self.friction[2]) * v2;
        let incidence = [
            self.rs * (ws - wp) + v * self.shock_angle[0],
            self.rp * (wp - wt) + v * self.shock_angle[1],
            self.rt * (wt - ws) + v * self.shock_angle[2],
        ];
        let shock = self.half_rho_csh * incidence.iter().map(|x| x * x).sum::<f64>();
        let loss = friction + shock;
        let mut f = [
            u[0] - g_p * flow,
            u[1] - g_t * flow,
            -g_s * flow,
            g_p * wp + g_t * wt + g_s * ws - loss,
        ];
        if !self.mass_factored {
            return false;
        }
        cholesky_substitute(&self.mass_factor, &mut f);
        *qdot = f;
        true
    }
}

fn interpreted() -> InterpretedSystem {
    let builtin = builtin_model("torque_converter").expect("shipped");
    let model = parse_builtin(builtin).model.expect("reads");
    let graph = graphsim_core::check(&model).graph.expect("checks");
    InterpretedSystem::new(graphsim_symbolic::derive(&graph).expect("derives"))
        .expect("consistent equations")
}

const Q: [f64; 4] = [688.5, 512.9, 35.0, 0.0797];
const U: [f64; 2] = [510.0, -500.0];

fn right_hand_side(c: &mut Criterion) {
    let mut generated = torque_converter::Simulator::default();
    let hand = HandWritten::new(generated.params());
    let mut interpreted = interpreted();
    let mode = generated
        .find_mode(&[
            ("22".to_owned(), "free".to_owned()),
            ("flow".to_owned(), "forward".to_owned()),
        ])
        .expect("the free-stator forward mode");
    // The three compute the same q̇ before any of them is timed.
    let (mut a, mut b, mut d) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    assert!(generated.rate(mode, 0.0, &Q, &U, &mut a).is_ok());
    assert!(hand.rate(&Q, &U, &mut b));
    assert!(interpreted.rate(mode, 0.0, &Q, &U, &mut d).is_ok());
    for k in 0..4 {
        assert!(
            (a[k] - b[k]).abs() <= 1e-9 * a[k].abs().max(1.0),
            "{a:?} vs {b:?}"
        );
        assert!(
            (a[k] - d[k]).abs() <= 1e-12 * a[k].abs().max(1.0),
            "{a:?} vs {d:?}"
        );
    }
    let mut group = c.benchmark_group("rate");
    group.bench_function("generated", |bench| {
        let mut out = [0.0; 4];
        bench.iter(|| {
            let _ = generated.rate(mode, 0.0, black_box(&Q), black_box(&U), &mut out);
            black_box(out)
        })
    });
    group.bench_function("hand_written", |bench| {
        let mut out = [0.0; 4];
        bench.iter(|| {
            hand.rate(black_box(&Q), black_box(&U), &mut out);
            black_box(out)
        })
    });
    group.bench_function("interpreted", |bench| {
        let mut out = [0.0; 4];
        bench.iter(|| {
            let _ = interpreted.rate(mode, 0.0, black_box(&Q), black_box(&U), &mut out);
            black_box(out)
        })
    });
    group.finish();
}

fn paper_forward(c: &mut Criterion) {
    let model = parse_builtin(builtin_model("torque_converter").expect("shipped"))
        .model
        .expect("reads");
    let interpreted = interpreted();
    for rtol in [1e-5, 1e-8] {
        let mut group = c.benchmark_group(format!("paper_forward_rtol_{rtol:e}"));
        group.sample_size(20);
        let systems: [(&str, Box<dyn HybridSystem>); 2] = [
            (
                "generated",
                Box::new(torque_converter::Simulator::default()),
            ),
            ("interpreted", Box::new(interpreted.clone())),
        ];
        for (name, mut system) in systems {
            let mut plan = plan(&model, "paper-forward", system.as_ref()).expect("plans");
            plan.settings.method = graphsim_core::sim::Method::Rkf45;
            plan.settings.rtol = rtol;
            plan.settings.atol = rtol * 1e-3;
            let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
            let setup = plan.setup(&inputs);
            group.bench_with_input(BenchmarkId::from_parameter(name), &setup, |bench, setup| {
                bench.iter(|| simulate(system.as_mut(), setup).expect("runs"))
            });
        }
        group.finish();
    }
}

fn derivation(c: &mut Criterion) {
    let builtin = builtin_model("torque_converter").expect("shipped");
    let model = parse_builtin(builtin).model.expect("reads");
    let graph = graphsim_core::check(&model).graph.expect("checks");
    let mut group = c.benchmark_group("derive_and_generate");
    group.sample_size(10);
    group.bench_function("torque_converter", |bench| {
        bench.iter(|| {
            let equations = graphsim_symbolic::derive(&graph).expect("derives");
            graphsim_codegen::source(&equations, graph.model(), builtin.source, builtin.path)
                .expect("generates")
        })
    });
    group.finish();
}

fn report_ratios() {
    println!("\nratios of medians (the latest estimates of each benchmark):");
    let pairs = [
        ("rate", "generated", "hand_written"),
        ("rate", "interpreted", "generated"),
        ("paper_forward_rtol_1e-5", "interpreted", "generated"),
        ("paper_forward_rtol_1e-8", "interpreted", "generated"),
    ];
    for (group, slow, fast) in pairs {
        if let (Some(a), Some(b)) = (median(group, slow), median(group, fast)) {
            println!(
                "  {group}: {slow} {:.1} ns / {fast} {:.1} ns = {:.2}",
                a,
                b,
                a / b
            );
        }
    }
    if let Some(d) = median("derive_and_generate", "torque_converter") {
        println!("  derive_and_generate: torque_converter {:.1} ms", d / 1e6);
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    right_hand_side(&mut c);
    paper_forward(&mut c);
    derivation(&mut c);
    c.final_summary();
    report_ratios();
}
