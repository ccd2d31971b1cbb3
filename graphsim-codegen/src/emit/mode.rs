//! One mode's code: its tape functions, its arm of each of the simulator's methods,
//! its static tables, and the fields a constant mass matrix's factor needs.

use super::function::{Emitted, Signature, mode_tape};
use super::names::index;
use super::tape::Hoisted;
use crate::CodegenError;
use graphsim_core::VariableKind;
use graphsim_core::equations::{Direction, Equations, ModeEquations, SparseMatrix};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// Up to this many states a mode's mass matrix is solved as a fixed-size dense array
/// (fast for a handful of states); beyond, by the runtime's sparse factorization.
pub(super) const DENSE_STATES: usize = 16;

/// Everything one mode adds to the simulator module.
#[derive(Default)]
pub(super) struct ModeCode {
    /// Its tape functions, formatted as each is made (a large mode's tapes are most of
    /// the module: holding them all as tokens took gigabytes at 10,000 states), or the
    /// the first that did not parse.
    pub(super) functions: String,
    pub(super) syntax_error: Option<CodegenError>,
    /// Its tables: the patterns of M and the Jacobians, the states.
    pub(super) statics: Vec<TokenStream>,
    /// Its arm of `rate`, `outputs`, `mass_and_rhs`, `jacobians`, `parameter_derivatives`.
    pub(super) rate: TokenStream,
    pub(super) outputs: TokenStream,
    pub(super) mass: TokenStream,
    pub(super) jacobian: TokenStream,
    pub(super) sensitivity: TokenStream,
    /// Its arm of `io_jacobians`, where the IR has the input and output Jacobians.
    pub(super) io: Option<TokenStream>,
    /// Its `ModeInfo`.
    pub(super) info: TokenStream,
    /// Its entry of `Simulator::factors` (a sparse factorization for a large mode).
    pub(super) factor_init: TokenStream,
    /// For a mass matrix of the parameters alone, factored once per parameter set: the
    /// factor's fields, their initial values, and the factorization.
    pub(super) mass_fields: TokenStream,
    pub(super) mass_field_inits: TokenStream,
    pub(super) mass_factorization: TokenStream,
    /// The simulator's scratch this mode needs: temporaries of split functions, and
    /// values (M's entries, the sensitivity forcing) too many for the stack.
    pub(super) scratch_temps: usize,
    pub(super) scratch_values: usize,
}

/// What every piece of one mode's code refers to.
struct Mode<'e> {
    k: usize,
    mode: &'e ModeEquations,
    equations: &'e Equations,
    /// States, inputs, parameters.
    sizes: [usize; 3],
}

impl Mode<'_> {
    fn n(&self) -> proc_macro2::Literal {
        index(self.sizes[0])
    }

    fn nu(&self) -> proc_macro2::Literal {
        index(self.sizes[1])
    }

    fn dynamics(&self) -> proc_macro2::Ident {
        format_ident!("dynamics_{}", self.k)
    }

    fn pattern_name(&self, which: &str) -> proc_macro2::Ident {
        format_ident!("{}_PATTERN_{}", which, self.k)
    }

    fn signature(
        &self,
        name: String,
        doc: String,
        outputs: Vec<(&'static str, usize)>,
    ) -> Signature {
        Signature {
            name: format_ident!("{}", name),
            doc,
            sizes: self.sizes,
            outputs,
        }
    }

    /// The state, the inputs and q̇ = 0 as arrays (M and f do not read q', which the
    /// tape functions all take: zeros stand in).
    fn q_and_u(&self) -> TokenStream {
        let (n, nu) = (self.n(), self.nu());
        quote! {
            let q = graphsim_core::sim::array::<#n>("the state", q)?;
            let u = graphsim_core::sim::array::<#nu>("the inputs", u)?;
            let zero = graphsim_core::sim::array::<#n>("q'", &ZERO_RATE[..#n])?;
        }
    }

    /// The state, its rate and the inputs as arrays.
    fn q_qdot_u(&self) -> TokenStream {
        let (n, nu) = (self.n(), self.nu());
        quote! {
            let q = graphsim_core::sim::array::<#n>("the state", q)?;
            let qdot = graphsim_core::sim::array::<#n>("the state's rate", qdot)?;
            let u = graphsim_core::sim::array::<#nu>("the inputs", u)?;
        }
    }
}

/// A pattern as a static table of (row, column).
fn pattern_table(name: &proc_macro2::Ident, doc: &str, matrix: &SparseMatrix) -> TokenStream {
    let count = index(matrix.entries.len());
    let entries = matrix.entries.iter().map(|e| {
        let (r, c) = (index(e.row), index(e.column));
        quote!((#r, #c))
    });
    quote! {
        #[doc = #doc]
        static #name: [(usize, usize); #count] = [#(#entries),*];
    }
}

/// One mode's code. The tapes are written in the order dynamics, outputs, Jacobians,
/// sensitivities, which is the order their parameter-only values enter `hoisted`.
pub(super) fn mode_code(
    k: usize,
    mode: &ModeEquations,
    equations: &Equations,
    hoisted: &mut Hoisted,
) -> ModeCode {
    let m = Mode {
        k,
        mode,
        equations,
        sizes: [
            mode.states.len(),
            equations.inputs.len(),
            equations.parameters.len(),
        ],
    };
    let mut code = ModeCode {
        factor_init: quote!(None),
        ..ModeCode::default()
    };
    code.statics.push(pattern_table(
        &m.pattern_name("MASS"),
        " Row and column of each entry of the mass matrix that is not zero.",
        &mode.mass_matrix,
    ));
    code.statics.push(pattern_table(
        &m.pattern_name("JACOBIAN"),
        " Row and column of each entry of df/dq that is not zero.",
        &mode.jacobian,
    ));
    code.statics.push(pattern_table(
        &m.pattern_name("MASS_JACOBIAN"),
        " Row and column of each entry of d(M v)/dq that is not zero.",
        &mode.mass_jacobian,
    ));
    let dynamics = dynamics_function(&m, hoisted);
    code.add(dynamics);
    rate_arm(&m, &mut code);
    code.mass = mass_arm(&m);
    let outputs = outputs_function(&m, hoisted);
    code.add(outputs);
    code.outputs = outputs_arm(&m);
    let jacobian = jacobian_function(&m, hoisted);
    code.add(jacobian);
    code.jacobian = jacobian_arm(&m);
    let sensitivity = sensitivity_function(&m, hoisted);
    code.add(sensitivity);
    code.scratch_values = code.scratch_values.max(mode.tapes.sensitivity.outputs);
    code.sensitivity = sensitivity_arm(&m);
    if let Some(io) = &mode.io_jacobians {
        io_code(&m, io, hoisted, &mut code);
    }
    mode_info(&m, &mut code);
    code
}

/// The input and output Jacobians: their patterns, their function and its arm.
fn io_code(
    m: &Mode<'_>,
    io: &graphsim_core::equations::IoJacobians,
    hoisted: &mut Hoisted,
    code: &mut ModeCode,
) {
    for (name, matrix) in IO_PATTERNS.iter().zip(io.matrices()) {
        code.statics.push(pattern_table(
            &m.pattern_name(name),
            " Row and column of each entry (not zero) of one of the input and output Jacobians.",
            matrix,
        ));
    }
    let entries: usize = io.matrices().iter().map(|x| x.entries.len()).sum();
    let sig = m.signature(
        format!("io_jacobians_{}", m.k),
        format!(
            " Mode `{}`: the entries of df/du, then those of dg/dq, dg/dq' and dg/du of the outputs g.",
            m.mode.name
        ),
        vec![("out", entries)],
    );
    let emitted = mode_tape(
        &sig,
        &io.tape,
        m.mode.layout,
        &|o| {
            let o = index(o);
            quote!(out[#o])
        },
        hoisted,
    );
    code.add(emitted);
    let (ki, name, count) = (
        index(m.k),
        format_ident!("io_jacobians_{}", m.k),
        index(entries),
    );
    let q_qdot_u = m.q_qdot_u();
    code.io = Some(quote! {
        #ki => {
            #q_qdot_u
            let out = graphsim_core::sim::array_mut::<#count>("the input and output Jacobians' entries", out)?;
            #name(t, q, qdot, u, &self.p, &self.pre, out, &mut self.tmp);
            Ok(())
        }
    });
}

/// The names of the input and output Jacobians' pattern tables, in `IoJacobians` order.
const IO_PATTERNS: [&str; 4] = ["RHS_INPUT", "OUTPUT_STATE", "OUTPUT_RATE", "OUTPUT_INPUT"];

impl ModeCode {
    fn add(&mut self, emitted: Emitted) {
        self.scratch_temps = self.scratch_temps.max(emitted.temps);
        if self.syntax_error.is_none() {
            match emitted.text {
                Ok(formatted) => self.functions.push_str(&formatted),
                Err(e) => self.syntax_error = Some(e),
            }
        }
    }
}

/// Mass matrix (its entries) and right-hand side.
fn dynamics_function(m: &Mode<'_>, hoisted: &mut Hoisted) -> Emitted {
    let nnz = m.mode.mass_matrix.entries.len();
    let sig = m.signature(
        format!("dynamics_{}", m.k),
        format!(
            " Mode `{}`: the entries of the mass matrix M and the right-hand side f of M q' = f.",
            m.mode.name
        ),
        vec![("m", nnz), ("f", m.sizes[0])],
    );
    mode_tape(
        &sig,
        &m.mode.tapes.dynamics,
        m.mode.layout,
        &|o| {
            if o < nnz {
                let o = index(o);
                quote!(m[#o])
            } else {
                let i = index(o - nnz);
                quote!(f[#i])
            }
        },
        hoisted,
    )
}

/// The arm of `rate`: M q' = f solved by division where M is diagonal, by a fixed-size
/// Cholesky or LU for a small mode (a factor kept per parameter set where M depends on
/// them alone), by the sparse factorization for a large one.
fn rate_arm(m: &Mode<'_>, code: &mut ModeCode) {
    let mode = m.mode;
    let entries = &mode.mass_matrix.entries;
    let (n, nnz) = (mode.states.len(), entries.len());
    let dense = n <= DENSE_STATES;
    let rate = if dense && nnz == n && mode.mass_matrix.is_diagonal() {
        diagonal_rate(m)
    } else if dense {
        dense_rate(m, code)
    } else {
        sparse_rate(m, code)
    };
    let (ki, q_and_u) = (index(m.k), m.q_and_u());
    code.rate = quote! {
        #ki => {
            #q_and_u
            #rate
        }
    };
    if !dense {
        code.scratch_values = code.scratch_values.max(nnz);
    }
}

/// A small mode's M entries and f, on the stack.
fn evaluate_on_stack(m: &Mode<'_>) -> TokenStream {
    let (nnz, n, name) = (index(m.mode.mass_matrix.entries.len()), m.n(), m.dynamics());
    quote! {
        let mut m = [0.0f64; #nnz];
        let mut f = [0.0f64; #n];
        #name(t, q, zero, u, &self.p, &self.pre, &mut m, &mut f, &mut self.tmp);
    }
}

/// Each state's own inertia or capacitance: q'_i = f_i / m_i.
fn diagonal_rate(m: &Mode<'_>) -> TokenStream {
    let evaluate = evaluate_on_stack(m);
    let n = m.n();
    let divisions = m.mode.mass_matrix.entries.iter().enumerate().map(|(k, e)| {
        let (i, k) = (index(e.row), index(k));
        quote!(f[#i] /= m[#k];)
    });
    quote! {
        #evaluate
        #(#divisions)*
        *graphsim_core::sim::array_mut::<#n>("the state's rate", qdot)? = f;
        graphsim_core::sim::finite_rate(&f)
    }
}

/// M's entries spread over a fixed-size `mm`.
fn scatter_dense(m: &Mode<'_>) -> Vec<TokenStream> {
    m.mode
        .mass_matrix
        .entries
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let (r, c, k) = (index(e.row), index(e.column), index(k));
            quote!(mm[#r][#c] = m[#k];)
        })
        .collect()
}

fn dense_rate(m: &Mode<'_>, code: &mut ModeCode) -> TokenStream {
    let evaluate = evaluate_on_stack(m);
    let scatter = scatter_dense(m);
    let (n, mode) = (m.n(), m.mode);
    let symmetric = mode.mass_matrix.is_symmetric();
    if symmetric && mode.constant_mass {
        return constant_dense_rate(m, code, evaluate, &scatter);
    }
    let solver = if symmetric {
        quote!(graphsim_core::sim::cholesky_solve)
    } else {
        quote!(graphsim_core::sim::lu_solve)
    };
    quote! {
        #evaluate
        let mut mm = [[0.0f64; #n]; #n];
        #(#scatter)*
        #solver(&mut mm, &mut f)?;
        *graphsim_core::sim::array_mut::<#n>("the state's rate", qdot)? = f;
        Ok(())
    }
}

/// M of the parameters alone: factored with them, substituted per call.
fn constant_dense_rate(
    m: &Mode<'_>,
    code: &mut ModeCode,
    evaluate: TokenStream,
    scatter: &[TokenStream],
) -> TokenStream {
    let (n, nu, nnz, name) = (
        m.n(),
        m.nu(),
        index(m.mode.mass_matrix.entries.len()),
        m.dynamics(),
    );
    let (factor, factored) = (
        format_ident!("mass_factor_{}", m.k),
        format_ident!("mass_factored_{}", m.k),
    );
    code.mass_fields = quote! {
        /// The Cholesky factor of this mode's mass matrix (the parameters' alone).
        #factor: [[f64; #n]; #n],
        #factored: bool,
    };
    code.mass_field_inits = quote!(#factor: [[0.0; #n]; #n], #factored: false,);
    code.mass_factorization = quote! {
        if let Ok(zero) = <&[f64; #n]>::try_from(&ZERO_RATE[..#n]) {
            let mut m = [0.0f64; #nnz];
            let mut f = [0.0f64; #n];
            #name(0.0, zero, zero, &[0.0; #nu], &self.p, &self.pre, &mut m, &mut f, &mut self.tmp);
            let mut mm = [[0.0f64; #n]; #n];
            #(#scatter)*
            self.#factored = graphsim_core::sim::cholesky_factor(&mut mm).is_ok();
            self.#factor = mm;
        }
    };
    quote! {
        #evaluate
        if !self.#factored {
            return Err(graphsim_core::sim::SystemError::SingularMass);
        }
        graphsim_core::sim::cholesky_substitute(&self.#factor, &mut f);
        *graphsim_core::sim::array_mut::<#n>("the state's rate", qdot)? = f;
        graphsim_core::sim::finite_rate(&f)
    }
}

/// A large mode: M's entries in the simulator's scratch, solved by the sparse
/// factorization of its pattern (fill worked out when the simulator is built).
fn sparse_rate(m: &Mode<'_>, code: &mut ModeCode) -> TokenStream {
    let (n, nu, ki, name) = (m.n(), m.nu(), index(m.k), m.dynamics());
    let nnz = index(m.mode.mass_matrix.entries.len());
    let pattern = m.pattern_name("MASS");
    code.factor_init = quote!(Some(graphsim_core::sim::SparseLu::new(#n, &#pattern)));
    let fetch = quote! {
        let f = graphsim_core::sim::array_mut::<#n>("the state's rate", qdot)?;
        let m = graphsim_core::sim::prefix_mut::<#nnz>("the mass matrix scratch", &mut self.values)?;
        let factor = self.factors[#ki]
            .as_mut()
            .ok_or(graphsim_core::sim::SystemError::Unsupported("the sparse factorization"))?;
        #name(t, q, zero, u, &self.p, &self.pre, m, f, &mut self.tmp);
    };
    if !m.mode.constant_mass {
        return quote! {
            #fetch
            Ok(factor.solve(m, f)?)
        };
    }
    code.mass_factorization = quote! {
        if let (Ok(zero), Some(Ok(m)), Some(factor)) = (
            <&[f64; #n]>::try_from(&ZERO_RATE[..#n]),
            self.values.get_mut(..#nnz).map(<&mut [f64; #nnz]>::try_from),
            self.factors[#ki].as_mut(),
        ) {
            let mut f = vec![0.0f64; #n];
            if let Ok(f) = <&mut [f64; #n]>::try_from(&mut f[..]) {
                #name(0.0, zero, zero, &[0.0; #nu], &self.p, &self.pre, m, f, &mut self.tmp);
                let _ = factor.factor(m);
            }
        }
    };
    quote! {
        #fetch
        Ok(factor.substitute(f)?)
    }
}

/// The arm of `mass_and_rhs`: M's entries in its pattern's order, and f.
fn mass_arm(m: &Mode<'_>) -> TokenStream {
    let (n, ki, name) = (m.n(), index(m.k), m.dynamics());
    let nnz = index(m.mode.mass_matrix.entries.len());
    let q_and_u = m.q_and_u();
    quote! {
        #ki => {
            #q_and_u
            let m = graphsim_core::sim::array_mut::<#nnz>("M's entries", m)?;
            let f = graphsim_core::sim::array_mut::<#n>("f", f)?;
            #name(t, q, zero, u, &self.p, &self.pre, m, f, &mut self.tmp);
            Ok(())
        }
    }
}

/// Outputs and guards.
fn outputs_function(m: &Mode<'_>, hoisted: &mut Hoisted) -> Emitted {
    let sig = m.signature(
        format!("outputs_{}", m.k),
        format!(" Mode `{}`: the outputs, then the guards.", m.mode.name),
        vec![("out", m.mode.tapes.outputs.outputs)],
    );
    mode_tape(
        &sig,
        &m.mode.tapes.outputs,
        m.mode.layout,
        &|o| {
            let o = index(o);
            quote!(out[#o])
        },
        hoisted,
    )
}

fn outputs_arm(m: &Mode<'_>) -> TokenStream {
    let (ki, name) = (index(m.k), format_ident!("outputs_{}", m.k));
    let count = index(m.mode.tapes.outputs.outputs);
    let q_qdot_u = m.q_qdot_u();
    quote! {
        #ki => {
            #q_qdot_u
            let out = graphsim_core::sim::prefix_mut::<#count>("the outputs", out)?;
            #name(t, q, qdot, u, &self.p, &self.pre, out, &mut self.tmp);
            Ok(())
        }
    }
}

/// The Jacobians, each in its pattern's order.
fn jacobian_function(m: &Mode<'_>, hoisted: &mut Hoisted) -> Emitted {
    let split = m.mode.jacobian.entries.len();
    let sig = m.signature(
        format!("jacobian_{}", m.k),
        format!(
            " Mode `{}`: the entries of df/dq, then those of d(M v)/dq with v = q'.",
            m.mode.name
        ),
        vec![("df", split), ("dmv", m.mode.mass_jacobian.entries.len())],
    );
    mode_tape(
        &sig,
        &m.mode.tapes.jacobian,
        m.mode.layout,
        &|o| {
            if o < split {
                let o = index(o);
                quote!(df[#o])
            } else {
                let o = index(o - split);
                quote!(dmv[#o])
            }
        },
        hoisted,
    )
}

fn jacobian_arm(m: &Mode<'_>) -> TokenStream {
    let (ki, name) = (index(m.k), format_ident!("jacobian_{}", m.k));
    let nj = index(m.mode.jacobian.entries.len());
    let nmj = index(m.mode.mass_jacobian.entries.len());
    let q_qdot_u = m.q_qdot_u();
    quote! {
        #ki => {
            #q_qdot_u
            let df = graphsim_core::sim::array_mut::<#nj>("df/dq's entries", df)?;
            let dmv = graphsim_core::sim::array_mut::<#nmj>("d(Mv)/dq's entries", dmv)?;
            #name(t, q, qdot, u, &self.p, &self.pre, df, dmv, &mut self.tmp);
            Ok(())
        }
    }
}

/// The forcing of the sensitivity equations, spread over every parameter.
fn sensitivity_function(m: &Mode<'_>, hoisted: &mut Hoisted) -> Emitted {
    let sig = m.signature(
        format!("sensitivity_{}", m.k),
        format!(
            " Mode `{}`: for each parameter it depends on, df/dp, then d(M v)/dp with v = q'.",
            m.mode.name
        ),
        vec![("d", m.mode.tapes.sensitivity.outputs)],
    );
    mode_tape(
        &sig,
        &m.mode.tapes.sensitivity,
        m.mode.layout,
        &|o| {
            let o = index(o);
            quote!(d[#o])
        },
        hoisted,
    )
}

fn sensitivity_arm(m: &Mode<'_>) -> TokenStream {
    let (ki, name, n) = (index(m.k), format_ident!("sensitivity_{}", m.k), m.n());
    let count = index(m.mode.tapes.sensitivity.outputs);
    let column_count = index(m.mode.sensitivities.len());
    let columns = m
        .equations
        .sensitivity_parameters(m.mode)
        .into_iter()
        .map(index);
    // Sizes are multiplied here, not in the generated code: with one state, `2 * 1`
    // there would trip clippy's identity_op in the user's crate.
    let states = m.sizes[0];
    let (forcing_len, stride) = (index(states * m.sizes[2]), index(2 * states));
    let q_qdot_u = m.q_qdot_u();
    // Without states there is no forcing to spread (and no chunk of length 0).
    let spread = (states > 0).then(|| {
        quote! {
            let columns: [usize; #column_count] = [#(#columns),*];
            for (forcing, column) in d.chunks_exact(#stride).zip(columns) {
                let (rhs, mass) = forcing.split_at(#n);
                if let Some(target) = out.chunks_exact_mut(#n).nth(column) {
                    for ((o, a), b) in target.iter_mut().zip(rhs).zip(mass) {
                        *o = a - b;
                    }
                }
            }
        }
    });
    quote! {
        #ki => {
            #q_qdot_u
            let d = graphsim_core::sim::prefix_mut::<#count>("the forcing scratch", &mut self.values)?;
            graphsim_core::sim::expect_len("the forcing", out.len(), #forcing_len)?;
            #name(t, q, qdot, u, &self.p, &self.pre, d, &mut self.tmp);
            out.fill(0.0);
            #spread
            Ok(())
        }
    }
}

/// What the runtime needs to know about the mode. States as a table read in a loop: a
/// large model's thousands of struct literals in one function would cost rustc more
/// than the table.
fn mode_info(m: &Mode<'_>, code: &mut ModeCode) {
    let mode = m.mode;
    let n = m.n();
    let elements = mode
        .elements
        .iter()
        .map(|(e, m)| quote!((#e.to_owned(), #m.to_owned())));
    let states = mode.states.iter().map(|s| {
        let (name, edge) = (&s.name, &s.edge);
        let across = s.variable == VariableKind::Across;
        quote!((#name, #edge, #across))
    });
    let states_name = format_ident!("STATES_{}", m.k);
    code.statics.push(quote! {
        /// Each state's name, edge and whether it is an across variable.
        static #states_name: [(&str, &str, bool); #n] = [#(#states),*];
    });
    let guards = mode.guards.iter().map(|g| {
        let (element, to) = (&g.element, &g.to);
        let direction = match g.direction {
            Direction::Rising => quote!(graphsim_core::equations::Direction::Rising),
            Direction::Falling => quote!(graphsim_core::equations::Direction::Falling),
        };
        quote!(graphsim_core::sim::GuardInfo::new(#element, #to, #direction))
    });
    let (mass, jacobian, mass_jacobian) = (
        m.pattern_name("MASS"),
        m.pattern_name("JACOBIAN"),
        m.pattern_name("MASS_JACOBIAN"),
    );
    let mode_name = &mode.name;
    code.info = quote! {
        graphsim_core::sim::ModeInfo::new(
            #mode_name,
            vec![#(#elements),*],
            #states_name.iter().map(|&(name, edge, across)| graphsim_core::equations::StateVariable::new(
                name,
                edge,
                if across { graphsim_core::VariableKind::Across } else { graphsim_core::VariableKind::Through },
            )).collect(),
            vec![#(#guards),*],
        )
        .with_patterns(&#mass[..], &#jacobian[..], &#mass_jacobian[..])
    };
    if let Some(io) = &mode.io_jacobians {
        let patterns = IO_PATTERNS.iter().zip(io.matrices()).map(|(name, x)| {
            let (table, rows, columns) = (m.pattern_name(name), index(x.rows), index(x.columns));
            quote!(graphsim_core::sim::Pattern::new(#rows, #columns, &#table[..]))
        });
        let info = &code.info;
        code.info = quote!(#info.with_io_patterns([#(#patterns),*]));
    }
}
