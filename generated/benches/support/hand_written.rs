//! The torque converter's free-stator, forward-flow right-hand side written by hand: the
//! reference the generated code is measured against, and the one right-hand side every
//! integrator of the peer benchmark steps.

use graphsim_core::sim::{cholesky_factor, cholesky_substitute};
use graphsim_generated::torque_converter;

/// The spec's section 3 for a free stator and forward flow, written by hand the way a
/// careful engineer would: parameter-only values computed once (M, a matrix of the
/// parameters alone, factored once), then M q̇ = Ψ − G q − ξ solved with the same
/// fixed-size Cholesky substitution the generated code uses.
pub struct HandWritten {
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
    pub fn new(p: &torque_converter::Params) -> HandWritten {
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
    pub fn rate(&self, q: &[f64; 4], u: &[f64; 2], qdot: &mut [f64; 4]) -> bool {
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
