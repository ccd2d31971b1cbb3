//! Tapes to Rust statements, and the module around them.

use crate::CodegenError;
use graphsim_core::VariableKind;
use graphsim_core::equations::{Direction, Equations, Function, Layout, Op, Slot, Tape};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use std::collections::HashMap;

/// The most operands one generated sum or product takes before it continues in the
/// next statement.
const LONGEST_OPERATION: usize = 64;

/// Up to this many states a mode's mass matrix is solved as a fixed-size dense array
/// (fast for a handful of states); beyond, by the runtime's sparse factorization.
const DENSE_STATES: usize = 16;

/// A tape function with more statements than this is split into parts that share their
/// temporaries through a scratch buffer, which keeps rustc's time linear in the model.
const STATEMENTS_PER_FUNCTION: usize = 400;

/// Parameter-only values, computed once per parameter set into `pre`.
#[derive(Default)]
struct Hoisted {
    statements: Vec<TokenStream>,
    /// Each value's place in the table, so that a value hoisted twice (a large model's
    /// stages share their parameters) is computed once.
    places: HashMap<String, usize>,
}

impl Hoisted {
    /// The table entry holding `value`, added if it is new.
    fn entry(&mut self, value: TokenStream) -> usize {
        let next = self.statements.len();
        let place = *self.places.entry(value.to_string()).or_insert(next);
        if place == next {
            let k = index(next);
            self.statements.push(quote!(pre[#k] = #value;));
        }
        place
    }
}

/// Which of a function's arguments its body reads.
#[derive(Default)]
struct Uses {
    t: bool,
    q: bool,
    qdot: bool,
    u: bool,
    p: bool,
    pre: bool,
    tmp: bool,
    /// How many scratch places the temporaries take (see [`temp_slots`]).
    tmp_slots: usize,
}

/// A scratch place for each of a tape's temporaries, shared between temporaries whose
/// lives do not overlap. Symbolica's export gives every intermediate its own temporary,
/// about five per state of a large model; sharing them keeps the scratch in the cache.
/// A place is reused only after the instruction of its last use (an instruction may be
/// written as several statements that read its operands after writing its target).
fn temp_slots(tape: &Tape) -> (Vec<usize>, usize) {
    let mut first = vec![usize::MAX; tape.temps];
    let mut last = vec![0usize; tape.temps];
    let mut touch = |slot: Slot, k: usize| {
        if let Slot::Temp(j) = slot {
            first[j] = first[j].min(k);
            last[j] = last[j].max(k);
        }
    };
    for (k, instruction) in tape.instructions.iter().enumerate() {
        touch(instruction.target, k);
        match &instruction.op {
            Op::Add(args) | Op::Mul(args) => args.iter().for_each(|&a| touch(a, k)),
            Op::Powi(a, _) | Op::Call(_, a) | Op::Copy(a) => touch(*a, k),
            Op::Powf(a, b) => {
                touch(*a, k);
                touch(*b, k);
            }
        }
    }
    let mut order: Vec<usize> = (0..tape.temps)
        .filter(|&j| first[j] != usize::MAX)
        .collect();
    order.sort_by_key(|&j| first[j]);
    let mut slots = vec![0usize; tape.temps];
    // (end of life, place), the earliest end first.
    let mut busy: std::collections::BinaryHeap<std::cmp::Reverse<(usize, usize)>> =
        std::collections::BinaryHeap::new();
    let mut free: Vec<usize> = Vec::new();
    let mut count = 0;
    for j in order {
        while let Some(&std::cmp::Reverse((end, place))) = busy.peek() {
            if end >= first[j] {
                break;
            }
            busy.pop();
            free.push(place);
        }
        let place = free.pop().unwrap_or_else(|| {
            count += 1;
            count - 1
        });
        slots[j] = place;
        busy.push(std::cmp::Reverse((last[j], place)));
    }
    (slots, count)
}

#[derive(Clone, Copy)]
enum Source {
    Pre(usize),
    Local,
}

fn literal(x: f64) -> TokenStream {
    if x.is_nan() {
        quote!(f64::NAN)
    } else if x == f64::INFINITY {
        quote!(f64::INFINITY)
    } else if x == f64::NEG_INFINITY {
        quote!(f64::NEG_INFINITY)
    } else if x < 0.0 {
        let l = Literal::f64_unsuffixed(-x);
        quote!(-#l)
    } else {
        let l = Literal::f64_unsuffixed(x);
        quote!(#l)
    }
}

fn index(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

/// How one tape's input slots read in generated code.
#[derive(Clone, Copy)]
enum Inputs {
    /// `[t, q, q̇, u, p]` of a mode.
    Mode(Layout),
    /// `[t, p]` of a scenario input.
    TimeAndParameters,
}

impl Inputs {
    /// The expression for input slot `i`, and whether it is a parameter.
    fn read(self, i: usize, uses: &mut Uses) -> (TokenStream, bool) {
        match self {
            Inputs::Mode(l) => {
                if i == Layout::TIME {
                    uses.t = true;
                    (quote!(t), false)
                } else if i < l.derivative(0) {
                    uses.q = true;
                    let k = index(i - l.state(0));
                    (quote!(q[#k]), false)
                } else if i < l.input(0) {
                    uses.qdot = true;
                    let k = index(i - l.derivative(0));
                    (quote!(qdot[#k]), false)
                } else if i < l.parameter(0) {
                    uses.u = true;
                    let k = index(i - l.input(0));
                    (quote!(u[#k]), false)
                } else {
                    uses.p = true;
                    let k = index(i - l.parameter(0));
                    (quote!(p[#k]), true)
                }
            }
            Inputs::TimeAndParameters => {
                if i == 0 {
                    uses.t = true;
                    (quote!(t), false)
                } else {
                    uses.p = true;
                    let k = index(i - 1);
                    (quote!(p[#k]), true)
                }
            }
        }
    }
}

/// An operand as a method receiver: only a negative literal needs parentheses.
fn receiver(x: TokenStream) -> TokenStream {
    if x.to_string().starts_with('-') {
        quote!((#x))
    } else {
        x
    }
}

fn call(f: Function, x: TokenStream) -> TokenStream {
    // The same arithmetic as `Function::apply`, so generated and interpreted runs agree.
    let x = receiver(x);
    match f {
        Function::Sin => quote!(#x.sin()),
        Function::Cos => quote!(#x.cos()),
        Function::Tan => quote!(#x.tan()),
        Function::Sec => quote!(1.0 / #x.cos()),
        Function::Exp => quote!(#x.exp()),
        Function::Log => quote!(#x.ln()),
        Function::Sqrt => quote!(#x.sqrt()),
        Function::Abs => quote!(#x.abs()),
        Function::Sign => quote!(graphsim_core::equations::sign(#x)),
    }
}

/// The statements of one tape. `output` names output slot `o`; parameter-only work goes
/// to `hoisted` when `hoist` is set.
fn body(
    tape: &Tape,
    inputs: Inputs,
    output: &dyn Fn(usize) -> TokenStream,
    mut hoisted: Option<&mut Hoisted>,
    uses: &mut Uses,
) -> Vec<TokenStream> {
    let (slots, slot_count) = temp_slots(tape);
    uses.tmp_slots = slot_count;
    // Where a temporary or an output lives in the generated code.
    let place = |slot: Slot| match slot {
        Slot::Temp(j) => {
            let j = index(slots[j]);
            quote!(tmp[#j])
        }
        Slot::Output(o) => output(o),
        Slot::Input(_) | Slot::Constant(_) => unreachable!("tapes write temporaries and outputs"),
    };
    let mut sources: HashMap<Slot, Source> = HashMap::new();
    let mut statements = Vec::new();
    for instruction in &tape.instructions {
        // Each operand's expression, and whether it depends on parameters only.
        let operand = |slot: Slot, uses: &mut Uses| -> (TokenStream, bool) {
            match slot {
                Slot::Input(i) => inputs.read(i, uses),
                Slot::Constant(c) => (literal(tape.constants[c]), true),
                Slot::Temp(_) | Slot::Output(_) => match sources.get(&slot) {
                    Some(Source::Pre(k)) => {
                        uses.pre = true;
                        let k = index(*k);
                        (quote!(pre[#k]), true)
                    }
                    _ => {
                        uses.tmp |= matches!(slot, Slot::Temp(_));
                        (place(slot), false)
                    }
                },
            }
        };
        let mut local = Uses::default();
        // `x = x + a` as `x += a` (a two-operand sum or product commutes exactly).
        let mut compound: Option<(bool, TokenStream, TokenStream)> = None;
        let mut continuation: Vec<TokenStream> = Vec::new();
        let mut continued_sum = false;
        let mut negate_after = false;
        let (value, constant) = match &instruction.op {
            Op::Add(args) | Op::Mul(args) => {
                let parts: Vec<(TokenStream, bool)> =
                    args.iter().map(|&a| operand(a, &mut local)).collect();
                // Folded by hand: `#(#xs)**` in quote is not a product.
                let add = matches!(instruction.op, Op::Add(_));
                let minus_one = literal(-1.0).to_string();
                let join = |items: Vec<TokenStream>| {
                    items.into_iter().reduce(|acc, e| {
                        if add {
                            quote!(#acc + #e)
                        } else {
                            quote!(#acc * #e)
                        }
                    })
                };
                // The parameter-only operands of a sum or product that also reads the
                // state are combined once per parameter set (the tape keeps them apart).
                let constants = parts.iter().filter(|(_, c)| *c).count();
                let parts = match hoisted.as_deref_mut() {
                    Some(h) if constants >= 2 && constants < parts.len() => {
                        let (fixed, varying): (Vec<_>, Vec<_>) =
                            parts.into_iter().partition(|(_, c)| *c);
                        let (signs, factors): (Vec<_>, Vec<_>) = fixed
                            .into_iter()
                            .map(|(e, _)| e)
                            .partition(|e| !add && e.to_string() == minus_one);
                        let combined = match join(factors) {
                            Some(product) if signs.len() % 2 == 1 => quote!(-(#product)),
                            Some(product) => product,
                            None if signs.len() % 2 == 1 => quote!(-1.0),
                            None => quote!(1.0),
                        };
                        let k = index(h.entry(combined));
                        // Every parameter the statement read is now inside the table entry.
                        local.p = false;
                        local.pre = true;
                        std::iter::once((quote!(pre[#k]), true))
                            .chain(varying)
                            .collect()
                    }
                    _ => parts,
                };
                let constant = parts.iter().all(|(_, c)| *c);
                // A factor of −1 is a negation (exact, so no bit changes).
                let negations = if add {
                    0
                } else {
                    parts
                        .iter()
                        .filter(|(e, _)| e.to_string() == minus_one)
                        .count()
                };
                let parts: Vec<(TokenStream, bool)> = if negations > 0 && negations < parts.len() {
                    parts
                        .into_iter()
                        .filter(|(e, _)| e.to_string() != minus_one)
                        .collect()
                } else {
                    parts
                };
                let negate =
                    negations % 2 == 1 && !parts.iter().all(|(e, _)| e.to_string() == minus_one);
                negate_after = negate && parts.len() > LONGEST_OPERATION;
                if parts.len() == 2 && !negate {
                    let target = place(instruction.target).to_string();
                    for (mine, other) in [(0, 1), (1, 0)] {
                        if parts[mine].0.to_string() == target && compound.is_none() {
                            compound = Some((add, parts[mine].0.clone(), parts[other].0.clone()));
                        }
                    }
                }
                // A sum of thousands of terms (a large model's stored energy) would nest
                // too deep for the parser and rustc: it continues in further statements,
                // adding on in the same order, so the rounding is the same.
                let mut operands: Vec<TokenStream> = parts.into_iter().map(|(e, _)| e).collect();
                if operands.len() > LONGEST_OPERATION {
                    continuation = operands.split_off(LONGEST_OPERATION);
                    continued_sum = add;
                }
                let joined =
                    join(operands).unwrap_or_else(|| if add { quote!(0.0) } else { quote!(1.0) });
                let value = if negate && continuation.is_empty() {
                    quote!(-(#joined))
                } else {
                    joined
                };
                // Continued statements are not hoisted: they are rare and the table takes one.
                (value, constant && continuation.is_empty())
            }
            Op::Powi(base, n) => {
                let (b, c) = operand(*base, &mut local);
                let n = Literal::i64_unsuffixed(*n);
                (quote!(graphsim_core::equations::powi(#b, #n)), c)
            }
            Op::Powf(base, exponent) => {
                let (b, c1) = operand(*base, &mut local);
                let (e, c2) = operand(*exponent, &mut local);
                let b = receiver(b);
                (quote!(#b.powf(#e)), c1 && c2)
            }
            Op::Call(f, x) => {
                let (x, c) = operand(*x, &mut local);
                (call(*f, x), c)
            }
            Op::Copy(x) => operand(*x, &mut local),
        };
        match (&mut hoisted, constant) {
            (Some(h), true) => {
                let k = h.entry(value);
                sources.insert(instruction.target, Source::Pre(k));
            }
            _ => {
                uses.t |= local.t;
                uses.q |= local.q;
                uses.qdot |= local.qdot;
                uses.u |= local.u;
                uses.p |= local.p;
                uses.tmp |= local.tmp;
                uses.pre |= local.pre;
                uses.tmp |= matches!(instruction.target, Slot::Temp(_));
                let target = place(instruction.target);
                match &compound {
                    Some((true, _, other)) => statements.push(quote!(#target += #other;)),
                    Some((false, _, other)) => statements.push(quote!(#target *= #other;)),
                    None => statements.push(quote!(#target = #value;)),
                }
                for group in continuation.chunks(LONGEST_OPERATION) {
                    statements.push(if continued_sum {
                        quote!(#target = #target #(+ #group)*;)
                    } else {
                        quote!(#target = #target #(* #group)*;)
                    });
                }
                if negate_after {
                    statements.push(quote!(#target = -#target;));
                }
                sources.insert(instruction.target, Source::Local);
            }
        }
    }
    // Outputs whose final value was hoisted are copied from the table.
    for o in 0..tape.outputs {
        match sources.get(&Slot::Output(o)) {
            Some(Source::Pre(k)) => {
                uses.pre = true;
                let k = index(*k);
                let target = output(o);
                statements.push(quote!(#target = pre[#k];));
            }
            Some(Source::Local) => {}
            None => {
                let target = output(o);
                statements.push(quote!(#target = 0.0;));
            }
        }
    }
    statements
}

fn argument(used: bool, name: &str) -> proc_macro2::Ident {
    if used {
        format_ident!("{}", name)
    } else {
        format_ident!("_{}", name)
    }
}

const KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "Self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
];

fn field(name: &str) -> proc_macro2::Ident {
    if KEYWORDS.contains(&name) {
        format_ident!("r#{}", name)
    } else {
        format_ident!("{}", name)
    }
}

/// One tape as a function `name(t, q, qdot, u, p, pre, <outputs>, tmp)`. `outputs` are
/// the parameters its statements write (e.g. `out: &mut [f64; 12]`). A short tape keeps
/// its temporaries in a local array (registers, in the end) and ignores `tmp`; a long one
/// is split into parts that pass them on through `tmp`, sized by [`Emitted::temps`].
struct Emitted {
    tokens: TokenStream,
    /// How many scratch values a caller's `tmp` must hold (0 for a short tape).
    temps: usize,
}

#[allow(clippy::too_many_arguments)]
fn tape_function(
    name: &proc_macro2::Ident,
    doc: &str,
    statements: Vec<TokenStream>,
    uses: &Uses,
    sizes: [usize; 3],
    outputs: TokenStream,
    output_names: TokenStream,
) -> Emitted {
    let [n, nu, np] = sizes.map(index);
    let temps = uses.tmp_slots;
    if statements.len() <= STATEMENTS_PER_FUNCTION {
        let (t, q, qdot, u, p, pre) = (
            argument(uses.t, "t"),
            argument(uses.q, "q"),
            argument(uses.qdot, "qdot"),
            argument(uses.u, "u"),
            argument(uses.p, "p"),
            argument(uses.pre, "pre"),
        );
        let local = uses.tmp.then(|| {
            let count = index(temps);
            quote!(let mut tmp = [0.0f64; #count];)
        });
        let tokens = quote! {
            #[doc = #doc]
            #[allow(clippy::too_many_arguments)]
            fn #name(#t: f64, #q: &[f64; #n], #qdot: &[f64; #n], #u: &[f64; #nu], #p: &[f64; #np], #pre: &[f64; PRE], #outputs, _tmp: &mut [f64]) {
                #local
                #(#statements)*
            }
        };
        return Emitted { tokens, temps: 0 };
    }
    let count = index(temps.max(1));
    let mut parts = Vec::new();
    let mut calls = Vec::new();
    for (k, chunk) in statements.chunks(STATEMENTS_PER_FUNCTION).enumerate() {
        let part = format_ident!("{}_part{}", name, k);
        parts.push(quote! {
            #[allow(clippy::too_many_arguments, unused_variables)]
            #[inline(never)]
            fn #part(t: f64, q: &[f64; #n], qdot: &[f64; #n], u: &[f64; #nu], p: &[f64; #np], pre: &[f64; PRE], #outputs, tmp: &mut [f64; #count]) {
                #(#chunk)*
            }
        });
        calls.push(quote!(#part(t, q, qdot, u, p, pre, #output_names, tmp);));
    }
    let tokens = quote! {
        #[doc = #doc]
        #[allow(clippy::too_many_arguments)]
        fn #name(t: f64, q: &[f64; #n], qdot: &[f64; #n], u: &[f64; #nu], p: &[f64; #np], pre: &[f64; PRE], #outputs, tmp: &mut [f64]) {
            let Some(Ok(tmp)) = tmp.get_mut(..#count).map(<&mut [f64; #count]>::try_from) else {
                return;
            };
            #(#calls)*
        }
        #(#parts)*
    };
    Emitted {
        tokens,
        temps: temps.max(1),
    }
}

/// A mode tape's statements, written through `output`, as a [`tape_function`].
#[allow(clippy::too_many_arguments)]
fn mode_tape(
    name: &proc_macro2::Ident,
    doc: &str,
    tape: &Tape,
    layout: Layout,
    sizes: [usize; 3],
    output: &dyn Fn(usize) -> TokenStream,
    outputs: TokenStream,
    output_names: TokenStream,
    hoisted: &mut Hoisted,
) -> Emitted {
    let mut uses = Uses::default();
    let statements = body(tape, Inputs::Mode(layout), output, Some(hoisted), &mut uses);
    tape_function(name, doc, statements, &uses, sizes, outputs, output_names)
}

/// The Rust source of a simulator for `equations`.
pub fn source(
    equations: &Equations,
    model_source: &str,
    origin: &str,
) -> Result<String, CodegenError> {
    let np = equations.parameters.len();
    let nu = equations.inputs.len();
    let np_lit = index(np);
    let nu_lit = index(nu);
    let mut hoisted = Hoisted::default();
    let mut functions = Vec::new();
    let mut rate_arms = Vec::new();
    let mut mass_arms = Vec::new();
    let mut output_arms = Vec::new();
    let mut jacobian_arms = Vec::new();
    let mut sensitivity_arms = Vec::new();
    let mut mode_infos = Vec::new();
    let output_names: Vec<String> = equations
        .modes
        .first()
        .map(|m| m.outputs.iter().map(|o| o.name.clone()).collect())
        .unwrap_or_default();
    // Scratch the simulator keeps for its large modes: temporaries of split functions,
    // and values (M's entries, the sensitivity forcing) too many for the stack.
    let mut scratch_temps = 0usize;
    let mut scratch_values = 0usize;
    let mut factor_inits = vec![quote!(None); equations.modes.len()];
    // Mass matrices of the parameters alone, factored once per parameter set.
    let (mut mass_fields, mut mass_field_inits, mut mass_factorizations) =
        (Vec::new(), Vec::new(), Vec::new());
    let mut patterns = Vec::new();
    for (k, mode) in equations.modes.iter().enumerate() {
        let n = mode.states.len();
        let n_lit = index(n);
        let ki = index(k);
        let sizes = [n, nu, np];
        let layout = mode.layout;
        let entries = &mode.mass_matrix.entries;
        let nnz = entries.len();
        let nnz_lit = index(nnz);
        let dense = n <= DENSE_STATES;
        // M's pattern, for scattering its entries and for the sparse factorization.
        let pattern_name = format_ident!("MASS_PATTERN_{}", k);
        let pattern = entries.iter().map(|e| {
            let (r, c) = (index(e.row), index(e.column));
            quote!((#r, #c))
        });
        patterns.push(quote! {
            /// Row and column of each entry of the mass matrix that is not zero.
            static #pattern_name: [(usize, usize); #nnz_lit] = [#(#pattern),*];
        });
        // Mass matrix (its entries) and right-hand side.
        let name = format_ident!("dynamics_{}", k);
        let doc = format!(
            " Mode `{}`: the entries of the mass matrix M and the right-hand side f of M q' = f.",
            mode.name
        );
        let emitted = mode_tape(
            &name,
            &doc,
            &mode.tapes.dynamics,
            layout,
            sizes,
            &|o| {
                if o < nnz {
                    let o = index(o);
                    quote!(m[#o])
                } else {
                    let i = index(o - nnz);
                    quote!(f[#i])
                }
            },
            quote!(m: &mut [f64; #nnz_lit], f: &mut [f64; #n_lit]),
            quote!(m, f),
            &mut hoisted,
        );
        scratch_temps = scratch_temps.max(emitted.temps);
        functions.push(emitted.tokens);
        // M and f do not read q', which the tape functions all take: zeros stand in.
        let q_and_u = quote! {
            let (Ok(q), Ok(u), Ok(zero)) = (
                <&[f64; #n_lit]>::try_from(q),
                <&[f64; #nu_lit]>::try_from(u),
                <&[f64; #n_lit]>::try_from(&ZERO_RATE[..#n_lit]),
            ) else {
                return false;
            };
        };
        let diagonal = nnz == n && mode.mass_matrix.is_diagonal();
        // A small mode's M entries and f, on the stack.
        let evaluate = quote! {
            let mut m = [0.0f64; #nnz_lit];
            let mut f = [0.0f64; #n_lit];
            #name(t, q, zero, u, &self.p, &self.pre, &mut m, &mut f, &mut self.tmp);
        };
        let rate = if diagonal && dense {
            // Each state's own inertia or capacitance: q'_i = f_i / m_i.
            let divisions = entries.iter().enumerate().map(|(k, e)| {
                let (i, k) = (index(e.row), index(k));
                quote!(f[#i] /= m[#k];)
            });
            quote! {
                #evaluate
                #(#divisions)*
                qdot.copy_from_slice(&f);
                f.iter().all(|x| x.is_finite())
            }
        } else if dense {
            let scatter: Vec<TokenStream> = entries
                .iter()
                .enumerate()
                .map(|(k, e)| {
                    let (r, c, k) = (index(e.row), index(e.column), index(k));
                    quote!(mm[#r][#c] = m[#k];)
                })
                .collect();
            let symmetric = mode.mass_matrix.is_symmetric();
            if symmetric && mode.constant_mass {
                // M of the parameters alone: factored with them, substituted per call.
                let (factor, factored) = (
                    format_ident!("mass_factor_{}", k),
                    format_ident!("mass_factored_{}", k),
                );
                mass_fields.push(quote! {
                    /// The Cholesky factor of this mode's mass matrix (the parameters' alone).
                    #factor: [[f64; #n_lit]; #n_lit],
                    #factored: bool,
                });
                mass_field_inits.push(quote!(#factor: [[0.0; #n_lit]; #n_lit], #factored: false,));
                mass_factorizations.push(quote! {
                    if let Ok(zero) = <&[f64; #n_lit]>::try_from(&ZERO_RATE[..#n_lit]) {
                        let mut m = [0.0f64; #nnz_lit];
                        let mut f = [0.0f64; #n_lit];
                        #name(0.0, zero, zero, &[0.0; #nu_lit], &self.p, &self.pre, &mut m, &mut f, &mut self.tmp);
                        let mut mm = [[0.0f64; #n_lit]; #n_lit];
                        #(#scatter)*
                        self.#factored = graphsim_core::sim::cholesky_factor(&mut mm);
                        self.#factor = mm;
                    }
                });
                quote! {
                    #evaluate
                    if !self.#factored {
                        return false;
                    }
                    graphsim_core::sim::cholesky_substitute(&self.#factor, &mut f);
                    qdot.copy_from_slice(&f);
                    f.iter().all(|x| x.is_finite())
                }
            } else {
                let solver = if symmetric {
                    quote!(graphsim_core::sim::cholesky_solve)
                } else {
                    quote!(graphsim_core::sim::lu_solve)
                };
                quote! {
                    #evaluate
                    let mut mm = [[0.0f64; #n_lit]; #n_lit];
                    #(#scatter)*
                    if !#solver(&mut mm, &mut f) {
                        return false;
                    }
                    qdot.copy_from_slice(&f);
                    true
                }
            }
        } else {
            factor_inits[k] =
                quote!(Some(graphsim_core::sim::SparseLu::new(#n_lit, &#pattern_name)));
            let fetch = quote! {
                let (Some(Ok(m)), Ok(f), Some(factor)) = (
                    self.values.get_mut(..#nnz_lit).map(<&mut [f64; #nnz_lit]>::try_from),
                    <&mut [f64; #n_lit]>::try_from(qdot),
                    self.factors[#ki].as_mut(),
                ) else {
                    return false;
                };
                #name(t, q, zero, u, &self.p, &self.pre, m, f, &mut self.tmp);
            };
            if mode.constant_mass {
                mass_factorizations.push(quote! {
                    if let (Ok(zero), Some(Ok(m)), Some(factor)) = (
                        <&[f64; #n_lit]>::try_from(&ZERO_RATE[..#n_lit]),
                        self.values.get_mut(..#nnz_lit).map(<&mut [f64; #nnz_lit]>::try_from),
                        self.factors[#ki].as_mut(),
                    ) {
                        let mut f = vec![0.0f64; #n_lit];
                        if let Ok(f) = <&mut [f64; #n_lit]>::try_from(&mut f[..]) {
                            #name(0.0, zero, zero, &[0.0; #nu_lit], &self.p, &self.pre, m, f, &mut self.tmp);
                            factor.factor(m);
                        }
                    }
                });
                quote! {
                    #fetch
                    factor.substitute(f)
                }
            } else {
                quote! {
                    #fetch
                    factor.solve(m, f)
                }
            }
        };
        rate_arms.push(quote! {
            #ki => {
                #q_and_u
                #rate
            }
        });
        scratch_values = scratch_values.max(nnz);
        mass_arms.push(quote! {
            #ki => {
                #q_and_u
                let (Some(Ok(values)), Ok(ff)) = (
                    self.values.get_mut(..#nnz_lit).map(<&mut [f64; #nnz_lit]>::try_from),
                    <&mut [f64; #n_lit]>::try_from(f),
                ) else {
                    return false;
                };
                #name(t, q, zero, u, &self.p, &self.pre, values, ff, &mut self.tmp);
                if m.len() != #n_lit * #n_lit {
                    return false;
                }
                m.fill(0.0);
                for (&(r, c), value) in #pattern_name.iter().zip(values.iter()) {
                    m[r * #n_lit + c] = *value;
                }
                true
            }
        });
        // Outputs and guards.
        let name = format_ident!("outputs_{}", k);
        let count = index(mode.tapes.outputs.outputs);
        let doc = format!(" Mode `{}`: the outputs, then the guards.", mode.name);
        let emitted = mode_tape(
            &name,
            &doc,
            &mode.tapes.outputs,
            layout,
            sizes,
            &|o| {
                let o = index(o);
                quote!(out[#o])
            },
            quote!(out: &mut [f64; #count]),
            quote!(out),
            &mut hoisted,
        );
        scratch_temps = scratch_temps.max(emitted.temps);
        functions.push(emitted.tokens);
        output_arms.push(quote! {
            #ki => {
                let (Ok(q), Ok(qdot), Ok(u), Some(Ok(out))) = (
                    <&[f64; #n_lit]>::try_from(q),
                    <&[f64; #n_lit]>::try_from(qdot),
                    <&[f64; #nu_lit]>::try_from(u),
                    out.get_mut(..#count).map(<&mut [f64; #count]>::try_from),
                ) else {
                    return;
                };
                #name(t, q, qdot, u, &self.p, &self.pre, out, &mut self.tmp);
            }
        });
        // Jacobians, written straight into their dense places.
        let name = format_ident!("jacobian_{}", k);
        let square = n * n;
        let count = index(2 * square);
        let doc = format!(
            " Mode `{}`: df/dq row by row, then d(M v)/dq with v = q' (dense, n x n each).",
            mode.name
        );
        let split = mode.jacobian.entries.len();
        let emitted = mode_tape(
            &name,
            &doc,
            &mode.tapes.jacobian,
            layout,
            sizes,
            &|o| {
                let (offset, e) = if o < split {
                    (0, &mode.jacobian.entries[o])
                } else {
                    (square, &mode.mass_jacobian.entries[o - split])
                };
                let place = index(offset + e.row * n + e.column);
                quote!(out[#place])
            },
            quote!(out: &mut [f64; #count]),
            quote!(out),
            &mut hoisted,
        );
        scratch_temps = scratch_temps.max(emitted.temps);
        functions.push(emitted.tokens);
        jacobian_arms.push(quote! {
            #ki => {
                let (Ok(q), Ok(qdot), Ok(u), Ok(out)) = (
                    <&[f64; #n_lit]>::try_from(q),
                    <&[f64; #n_lit]>::try_from(qdot),
                    <&[f64; #nu_lit]>::try_from(u),
                    <&mut [f64; #count]>::try_from(out),
                ) else {
                    return false;
                };
                out.fill(0.0);
                #name(t, q, qdot, u, &self.p, &self.pre, out, &mut self.tmp);
                true
            }
        });
        // The forcing of the sensitivity equations, spread over every parameter.
        let name = format_ident!("sensitivity_{}", k);
        let forcing = mode.tapes.sensitivity.outputs;
        let count = index(forcing);
        let doc = format!(
            " Mode `{}`: for each parameter it depends on, df/dp, then d(M v)/dp with v = q'.",
            mode.name
        );
        let emitted = mode_tape(
            &name,
            &doc,
            &mode.tapes.sensitivity,
            layout,
            sizes,
            &|o| {
                let o = index(o);
                quote!(d[#o])
            },
            quote!(d: &mut [f64; #count]),
            quote!(d),
            &mut hoisted,
        );
        scratch_temps = scratch_temps.max(emitted.temps);
        scratch_values = scratch_values.max(forcing);
        functions.push(emitted.tokens);
        let column_count = index(mode.sensitivities.len());
        let columns = mode.sensitivities.iter().map(|s| {
            let i = equations
                .parameters
                .iter()
                .position(|p| p.name == s.parameter)
                .expect("sensitivities are for the model's parameters");
            index(i)
        });
        sensitivity_arms.push(quote! {
            #ki => {
                let (Ok(q), Ok(qdot), Ok(u), Some(Ok(d))) = (
                    <&[f64; #n_lit]>::try_from(q),
                    <&[f64; #n_lit]>::try_from(qdot),
                    <&[f64; #nu_lit]>::try_from(u),
                    self.values.get_mut(..#count).map(<&mut [f64; #count]>::try_from),
                ) else {
                    return false;
                };
                if out.len() != #n_lit * #np_lit {
                    return false;
                }
                #name(t, q, qdot, u, &self.p, &self.pre, d, &mut self.tmp);
                out.fill(0.0);
                let columns: [usize; #column_count] = [#(#columns),*];
                for (slot, column) in columns.into_iter().enumerate() {
                    for j in 0..#n_lit {
                        out[column * #n_lit + j] = d[2 * #n_lit * slot + j] - d[2 * #n_lit * slot + #n_lit + j];
                    }
                }
                true
            }
        });
        // What the runtime needs to know about the mode.
        let mode_name = &mode.name;
        let elements = mode
            .elements
            .iter()
            .map(|(e, m)| quote!((#e.to_owned(), #m.to_owned())));
        // States as a table read in a loop: a large model's thousands of struct literals
        // in one function would cost rustc more than the table.
        let states = mode.states.iter().map(|s| {
            let (name, edge) = (&s.name, &s.edge);
            let across = s.variable == VariableKind::Across;
            quote!((#name, #edge, #across))
        });
        let states_name = format_ident!("STATES_{}", k);
        patterns.push(quote! {
            /// Each state's name, edge and whether it is an across variable.
            static #states_name: [(&str, &str, bool); #n_lit] = [#(#states),*];
        });
        let guards = mode.guards.iter().map(|g| {
            let (element, to) = (&g.element, &g.to);
            let direction = match g.direction {
                Direction::Rising => quote!(graphsim_core::equations::Direction::Rising),
                Direction::Falling => quote!(graphsim_core::equations::Direction::Falling),
            };
            quote!(graphsim_core::sim::GuardInfo { element: #element.to_owned(), to: #to.to_owned(), direction: #direction })
        });
        mode_infos.push(quote! {
            graphsim_core::sim::ModeInfo {
                name: #mode_name.to_owned(),
                elements: vec![#(#elements),*],
                states: #states_name.iter().map(|&(name, edge, across)| graphsim_core::equations::StateVariable {
                    name: name.to_owned(),
                    edge: edge.to_owned(),
                    variable: if across { graphsim_core::VariableKind::Across } else { graphsim_core::VariableKind::Through },
                }).collect(),
                guards: vec![#(#guards),*],
            }
        });
    }
    // Scenario inputs written as expressions of time.
    let mut scenario_arms = Vec::new();
    for (k, s) in equations.scenario_inputs.iter().enumerate() {
        let mut uses = Uses::default();
        let statements = body(
            &s.tape,
            Inputs::TimeAndParameters,
            &|_| quote!(out[0]),
            None,
            &mut uses,
        );
        let (t, p) = (argument(uses.t, "t"), argument(uses.p, "p"));
        let local = uses.tmp.then(|| {
            let count = index(uses.tmp_slots);
            quote!(let mut tmp = [0.0f64; #count];)
        });
        let name = format_ident!("scenario_input_{}", k);
        let doc = format!(
            " Scenario `{}`, input `{}`: {}",
            s.scenario, s.input, s.expression
        );
        functions.push(quote! {
            #[doc = #doc]
            fn #name(#t: f64, #p: &[f64; #np_lit]) -> f64 {
                let mut out = [0.0f64; 1];
                #local
                #(#statements)*
                out[0]
            }
        });
        let (scenario, input) = (&s.scenario, &s.input);
        scenario_arms.push(quote! {
            (#scenario, #input) => Some(Box::new(move |t| #name(t, &p))),
        });
    }

    let pre_count = index(hoisted.statements.len());
    let max_states = index(
        equations
            .modes
            .iter()
            .map(|m| m.states.len())
            .max()
            .unwrap_or(0),
    );
    let (scratch_temps, scratch_values) = (index(scratch_temps), index(scratch_values));
    // The table of a large model is filled by parts, as its tapes are written.
    let pre_parts: Vec<proc_macro2::Ident> =
        (0..hoisted.statements.len().div_ceil(STATEMENTS_PER_FUNCTION))
            .map(|k| format_ident!("precompute_part{}", k))
            .collect();
    let pre_chunks = hoisted
        .statements
        .chunks(STATEMENTS_PER_FUNCTION)
        .zip(&pre_parts)
        .map(|(chunk, part)| {
            quote! {
                #[inline(never)]
                fn #part(p: &[f64; #np_lit], pre: &mut [f64; PRE]) {
                    let _ = (&p, &pre);
                    #(#chunk)*
                }
            }
        });
    let fields = equations.parameters.iter().map(|p| {
        let f = field(&p.name);
        let doc = format!(" `{}` [{}]", p.name, p.unit);
        quote!(#[doc = #doc] pub #f: f64)
    });
    let defaults = equations.parameters.iter().map(|p| {
        let f = field(&p.name);
        let v = literal(p.value);
        quote!(#f: #v)
    });
    let to_array = equations.parameters.iter().map(|p| {
        let f = field(&p.name);
        quote!(self.#f)
    });
    let from_array = equations.parameters.iter().enumerate().map(|(i, p)| {
        let f = field(&p.name);
        let i = index(i);
        quote!(#f: values[#i])
    });
    let setters = equations.parameters.iter().map(|p| {
        let f = field(&p.name);
        let name = &p.name;
        quote!(#name => self.#f = value,)
    });
    let parameter_names = equations.parameters.iter().map(|p| &p.name);
    let input_names = equations.inputs.iter().map(|u| &u.name);
    let output_name_literals = output_names.iter();
    let output_count = index(output_names.len());
    let header = format!(
        " Simulator for model `{}`, generated by graphsim-codegen from `{origin}`. Do not edit: \
         regenerate from the model file.",
        equations.model
    );
    let p_pattern = if equations.scenario_inputs.is_empty() {
        quote!(_p)
    } else {
        quote!(p)
    };
    let scenario_match = if scenario_arms.is_empty() {
        quote!({
            let _ = (scenario, input);
            None
        })
    } else {
        quote!(match (scenario, input) {
            #(#scenario_arms)*
            _ => None,
        })
    };
    let tokens = quote! {

        /// The model file this simulator was generated from.
        pub const MODEL_SOURCE: &str = #model_source;
        /// Parameter names in the order of [`Params::to_array`].
        pub const PARAMETER_NAMES: [&str; #np_lit] = [#(#parameter_names),*];
        /// Input names in the order the simulator reads them.
        pub const INPUT_NAMES: [&str; #nu_lit] = [#(#input_names),*];
        /// Output names in the order the simulator writes them.
        pub const OUTPUT_NAMES: [&str; #output_count] = [#(#output_name_literals),*];
        const PRE: usize = #pre_count;
        /// Zeros for the q' argument of functions that do not read it.
        static ZERO_RATE: [f64; #max_states] = [0.0; #max_states];
        #(#patterns)*

        /// The model's parameters, in SI units, with the model file's values as defaults.
        /// Field names are the model file's (physics notation such as `Ip`, `alpha_p`).
        #[allow(non_snake_case)]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Params {
            #(#fields,)*
        }

        impl Default for Params {
            fn default() -> Self {
                Params { #(#defaults,)* }
            }
        }

        impl Params {
            pub fn to_array(&self) -> [f64; #np_lit] {
                [#(#to_array),*]
            }

            /// The inverse of [`Params::to_array`].
            pub fn from_array(values: &[f64; #np_lit]) -> Params {
                let _ = values;
                Params { #(#from_array,)* }
            }

            /// Sets a parameter by name; false if there is none of that name.
            pub fn set(&mut self, name: &str, value: f64) -> bool {
                match name {
                    #(#setters)*
                    _ => return false,
                }
                true
            }
        }

        /// Values that depend on the parameters only, computed once per parameter set.
        fn precompute(p: &[f64; #np_lit], pre: &mut [f64; PRE]) {
            let _ = (&p, &pre);
            #(#pre_parts(p, pre);)*
        }
        #(#pre_chunks)*

        /// The generated simulator: one per parameter set; cheap to clone.
        #[derive(Debug, Clone)]
        pub struct Simulator {
            params: Params,
            p: [f64; #np_lit],
            pre: [f64; PRE],
            modes: Vec<graphsim_core::sim::ModeInfo>,
            /// Temporaries of the split functions of large modes.
            tmp: Vec<f64>,
            /// Mass-matrix entries and sensitivity forcing of modes too large for the stack.
            values: Vec<f64>,
            /// The sparse factorization of each large mode's mass matrix (unread in a
            /// model whose modes are all small).
            #[allow(dead_code)]
            factors: Vec<Option<graphsim_core::sim::SparseLu>>,
            #(#mass_fields)*
            output_names: Vec<String>,
            input_names: Vec<String>,
            parameter_names: Vec<String>,
        }

        impl Default for Simulator {
            fn default() -> Self {
                Simulator::new(Params::default())
            }
        }

        impl Simulator {
            pub fn new(params: Params) -> Simulator {
                let p = params.to_array();
                let mut pre = [0.0f64; PRE];
                precompute(&p, &mut pre);
                let mut simulator = Simulator {
                    params,
                    p,
                    pre,
                    #(#mass_field_inits)*
                    modes: vec![#(#mode_infos),*],
                    tmp: vec![0.0; #scratch_temps],
                    values: vec![0.0; #scratch_values],
                    factors: vec![#(#factor_inits),*],
                    output_names: OUTPUT_NAMES.iter().map(|s| (*s).to_owned()).collect(),
                    input_names: INPUT_NAMES.iter().map(|s| (*s).to_owned()).collect(),
                    parameter_names: PARAMETER_NAMES.iter().map(|s| (*s).to_owned()).collect(),
                };
                simulator.factor_masses();
                simulator
            }

            /// Factors the mass matrices that depend on the parameters alone.
            fn factor_masses(&mut self) {
                #(#mass_factorizations)*
            }

            pub fn params(&self) -> &Params {
                &self.params
            }

            /// Changes the parameters (and recomputes what depends on them alone).
            pub fn set_params(&mut self, params: Params) {
                self.params = params;
                self.p = params.to_array();
                precompute(&self.p, &mut self.pre);
                self.factor_masses();
            }

            /// The Jacobians of `mode` at a point; false if the lengths do not fit.
            #[allow(clippy::too_many_arguments)]
            pub fn jacobian(&mut self, mode: usize, t: f64, q: &[f64], qdot: &[f64], u: &[f64], out: &mut [f64]) -> bool {
                match mode {
                    #(#jacobian_arms)*
                    _ => false,
                }
            }

            /// A scenario input written as an expression, as a function of time.
            pub fn scenario_input(&self, scenario: &str, input: &str) -> Option<graphsim_core::sim::TimeFunction> {
                let #p_pattern = self.p;
                #scenario_match
            }
        }

        impl graphsim_core::sim::HybridSystem for Simulator {
            fn modes(&self) -> &[graphsim_core::sim::ModeInfo] {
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
                &self.p
            }

            fn set_parameters(&mut self, values: &[f64]) {
                if let Ok(values) = <&[f64; #np_lit]>::try_from(values) {
                    self.set_params(Params::from_array(values));
                }
            }

            #[allow(clippy::too_many_arguments)]
            fn parameter_derivatives(&mut self, mode: usize, t: f64, q: &[f64], qdot: &[f64], u: &[f64], out: &mut [f64]) -> bool {
                match mode {
                    #(#sensitivity_arms)*
                    _ => false,
                }
            }

            fn rate(&mut self, mode: usize, t: f64, q: &[f64], u: &[f64], qdot: &mut [f64]) -> bool {
                match mode {
                    #(#rate_arms)*
                    _ => false,
                }
            }

            fn outputs(&mut self, mode: usize, t: f64, q: &[f64], qdot: &[f64], u: &[f64], out: &mut [f64]) {
                match mode {
                    #(#output_arms)*
                    _ => {}
                }
            }

            fn mass_and_rhs(&mut self, mode: usize, t: f64, q: &[f64], u: &[f64], m: &mut [f64], f: &mut [f64]) -> bool {
                match mode {
                    #(#mass_arms)*
                    _ => false,
                }
            }

            fn jacobians(&mut self, mode: usize, t: f64, q: &[f64], qdot: &[f64], u: &[f64], out: &mut [f64]) -> bool {
                self.jacobian(mode, t, q, qdot, u, out)
            }
        }

        #(#functions)*
    };
    let file: syn::File = syn::parse2(tokens).map_err(|e| CodegenError::Syntax(e.to_string()))?;
    // A plain comment, not `//!`: the file is pulled in with `include!`.
    Ok(format!("//{header}\n\n{}", prettyplease::unparse(&file)))
}
