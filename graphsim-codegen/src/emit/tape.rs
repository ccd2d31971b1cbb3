//! One tape's instructions as Rust statements: operands read from the function's
//! arguments, temporaries in shared scratch places, parameter-only work hoisted into a
//! table computed once per parameter set.

use super::names::{index, literal, receiver};
use graphsim_core::equations::{Function, Instruction, Layout, Op, Slot, Tape};
use proc_macro2::{Literal, TokenStream};
use quote::quote;
use std::collections::HashMap;

/// The most operands one generated sum or product takes before it continues in the
/// next statement.
pub(super) const LONGEST_OPERATION: usize = 64;

/// Parameter-only values, computed once per parameter set into `pre`.
#[derive(Default)]
pub(super) struct Hoisted {
    pub(super) statements: Vec<TokenStream>,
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
pub(super) struct Uses {
    pub(super) t: bool,
    pub(super) q: bool,
    pub(super) qdot: bool,
    pub(super) u: bool,
    pub(super) p: bool,
    pub(super) pre: bool,
    pub(super) tmp: bool,
    /// How many scratch places the temporaries take (see [`temp_slots`]).
    pub(super) tmp_slots: usize,
}

impl Uses {
    fn add(&mut self, other: &Uses) {
        self.t |= other.t;
        self.q |= other.q;
        self.qdot |= other.qdot;
        self.u |= other.u;
        self.p |= other.p;
        self.tmp |= other.tmp;
        self.pre |= other.pre;
    }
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

/// Where a temporary's or an output's current value is.
#[derive(Clone, Copy)]
enum Source {
    Pre(usize),
    Local,
}

/// How one tape's input slots read in generated code.
#[derive(Clone, Copy)]
pub(super) enum Inputs {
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

/// One instruction's value as an expression, and how to write it.
struct Value {
    expression: TokenStream,
    /// It depends on parameters only (so it can be hoisted).
    constant: bool,
    /// `x = x + a` as `x += a` (a two-operand sum or product commutes exactly):
    /// (a sum, the other operand).
    compound: Option<(bool, TokenStream)>,
    /// Operands beyond [`LONGEST_OPERATION`], added (or multiplied) on in further
    /// statements in the same order, so the rounding is the same.
    continuation: Vec<TokenStream>,
    continued_sum: bool,
    /// A long product with an odd number of −1 factors, negated after its continuation.
    negate_after: bool,
    uses: Uses,
}

impl Value {
    fn plain(expression: TokenStream, constant: bool, uses: Uses) -> Value {
        Value {
            expression,
            constant,
            compound: None,
            continuation: Vec::new(),
            continued_sum: false,
            negate_after: false,
            uses,
        }
    }
}

/// Writes one tape's statements.
struct TapeWriter<'t> {
    tape: &'t Tape,
    inputs: Inputs,
    output: &'t dyn Fn(usize) -> TokenStream,
    hoisted: Option<&'t mut Hoisted>,
    slots: Vec<usize>,
    sources: HashMap<Slot, Source>,
    statements: Vec<TokenStream>,
}

/// The statements of one tape. `output` names output slot `o`; parameter-only work goes
/// to `hoisted` when there is one.
pub(super) fn body(
    tape: &Tape,
    inputs: Inputs,
    output: &dyn Fn(usize) -> TokenStream,
    hoisted: Option<&mut Hoisted>,
    uses: &mut Uses,
) -> Vec<TokenStream> {
    let (slots, slot_count) = temp_slots(tape);
    uses.tmp_slots = slot_count;
    let mut writer = TapeWriter {
        tape,
        inputs,
        output,
        hoisted,
        slots,
        sources: HashMap::new(),
        statements: Vec::new(),
    };
    for instruction in &tape.instructions {
        let value = writer.value(instruction);
        writer.store(instruction.target, value, uses);
    }
    writer.hoisted_outputs(uses);
    writer.statements
}

impl TapeWriter<'_> {
    /// Where a temporary or an output lives in the generated code.
    fn place(&self, slot: Slot) -> TokenStream {
        match slot {
            Slot::Temp(j) => {
                let j = index(self.slots[j]);
                quote!(tmp[#j])
            }
            Slot::Output(o) => (self.output)(o),
            Slot::Input(_) | Slot::Constant(_) => {
                unreachable!("tapes write temporaries and outputs")
            }
        }
    }

    /// An operand's expression, and whether it depends on parameters only.
    fn operand(&self, slot: Slot, uses: &mut Uses) -> (TokenStream, bool) {
        match slot {
            Slot::Input(i) => self.inputs.read(i, uses),
            Slot::Constant(c) => (literal(self.tape.constants[c]), true),
            Slot::Temp(_) | Slot::Output(_) => match self.sources.get(&slot) {
                Some(Source::Pre(k)) => {
                    uses.pre = true;
                    let k = index(*k);
                    (quote!(pre[#k]), true)
                }
                _ => {
                    uses.tmp |= matches!(slot, Slot::Temp(_));
                    (self.place(slot), false)
                }
            },
        }
    }

    fn value(&mut self, instruction: &Instruction) -> Value {
        let mut uses = Uses::default();
        match &instruction.op {
            Op::Add(args) | Op::Mul(args) => {
                let add = matches!(instruction.op, Op::Add(_));
                let parts: Vec<(TokenStream, bool)> =
                    args.iter().map(|&a| self.operand(a, &mut uses)).collect();
                self.sum_or_product(instruction.target, add, parts, uses)
            }
            Op::Powi(base, n) => {
                let (b, c) = self.operand(*base, &mut uses);
                let n = Literal::i64_unsuffixed(*n);
                Value::plain(quote!(graphsim_core::equations::powi(#b, #n)), c, uses)
            }
            Op::Powf(base, exponent) => {
                let (b, c1) = self.operand(*base, &mut uses);
                let (e, c2) = self.operand(*exponent, &mut uses);
                let b = receiver(b);
                Value::plain(quote!(#b.powf(#e)), c1 && c2, uses)
            }
            Op::Call(f, x) => {
                let (x, c) = self.operand(*x, &mut uses);
                Value::plain(call(*f, x), c, uses)
            }
            Op::Copy(x) => {
                let (x, c) = self.operand(*x, &mut uses);
                Value::plain(x, c, uses)
            }
        }
    }

    /// A sum or product: its parameter-only operands combined once per parameter set,
    /// factors of −1 as a negation, two operands as a compound assignment, thousands of
    /// operands continued over several statements.
    fn sum_or_product(
        &mut self,
        target: Slot,
        add: bool,
        parts: Vec<(TokenStream, bool)>,
        mut uses: Uses,
    ) -> Value {
        let minus_one = literal(-1.0).to_string();
        let parts = self.combine_parameters(add, parts, &mut uses, &minus_one);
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
        let negate = negations % 2 == 1 && !parts.iter().all(|(e, _)| e.to_string() == minus_one);
        let negate_after = negate && parts.len() > LONGEST_OPERATION;
        let mut compound = None;
        if parts.len() == 2 && !negate {
            let target = self.place(target).to_string();
            for (mine, other) in [(0, 1), (1, 0)] {
                if parts[mine].0.to_string() == target && compound.is_none() {
                    compound = Some((add, parts[other].0.clone()));
                }
            }
        }
        // A sum of thousands of terms (a large model's stored energy) would nest too
        // deep for the parser and rustc: it continues in further statements.
        let mut operands: Vec<TokenStream> = parts.into_iter().map(|(e, _)| e).collect();
        let mut continuation = Vec::new();
        let mut continued_sum = false;
        if operands.len() > LONGEST_OPERATION {
            continuation = operands.split_off(LONGEST_OPERATION);
            continued_sum = add;
        }
        let joined =
            join(add, operands).unwrap_or_else(|| if add { quote!(0.0) } else { quote!(1.0) });
        let expression = if negate && continuation.is_empty() {
            quote!(-(#joined))
        } else {
            joined
        };
        Value {
            expression,
            // Continued statements are not hoisted: they are rare and the table takes one.
            constant: constant && continuation.is_empty(),
            compound,
            continuation,
            continued_sum,
            negate_after,
            uses,
        }
    }

    /// The parameter-only operands of a sum or product that also reads the state,
    /// combined once per parameter set (the tape keeps them apart).
    fn combine_parameters(
        &mut self,
        add: bool,
        parts: Vec<(TokenStream, bool)>,
        uses: &mut Uses,
        minus_one: &str,
    ) -> Vec<(TokenStream, bool)> {
        let constants = parts.iter().filter(|(_, c)| *c).count();
        let Some(h) = self.hoisted.as_deref_mut() else {
            return parts;
        };
        if constants < 2 || constants >= parts.len() {
            return parts;
        }
        let (fixed, varying): (Vec<_>, Vec<_>) = parts.into_iter().partition(|(_, c)| *c);
        let (signs, factors): (Vec<_>, Vec<_>) = fixed
            .into_iter()
            .map(|(e, _)| e)
            .partition(|e| !add && e.to_string() == minus_one);
        let combined = match join(add, factors) {
            Some(product) if signs.len() % 2 == 1 => quote!(-(#product)),
            Some(product) => product,
            None if signs.len() % 2 == 1 => quote!(-1.0),
            None => quote!(1.0),
        };
        let k = index(h.entry(combined));
        // Every parameter the statement read is now inside the table entry.
        uses.p = false;
        uses.pre = true;
        std::iter::once((quote!(pre[#k]), true))
            .chain(varying)
            .collect()
    }

    /// Hoists a parameter-only value, or writes the statements that compute it.
    fn store(&mut self, target: Slot, value: Value, uses: &mut Uses) {
        if value.constant
            && let Some(h) = self.hoisted.as_deref_mut()
        {
            let k = h.entry(value.expression);
            self.sources.insert(target, Source::Pre(k));
            return;
        }
        uses.add(&value.uses);
        uses.tmp |= matches!(target, Slot::Temp(_));
        let place = self.place(target);
        let expression = value.expression;
        self.statements.push(match value.compound {
            Some((true, other)) => quote!(#place += #other;),
            Some((false, other)) => quote!(#place *= #other;),
            None => quote!(#place = #expression;),
        });
        for group in value.continuation.chunks(LONGEST_OPERATION) {
            self.statements.push(if value.continued_sum {
                quote!(#place = #place #(+ #group)*;)
            } else {
                quote!(#place = #place #(* #group)*;)
            });
        }
        if value.negate_after {
            self.statements.push(quote!(#place = -#place;));
        }
        self.sources.insert(target, Source::Local);
    }

    /// Outputs whose final value was hoisted are copied from the table; outputs never
    /// written are zero.
    fn hoisted_outputs(&mut self, uses: &mut Uses) {
        for o in 0..self.tape.outputs {
            let target = (self.output)(o);
            match self.sources.get(&Slot::Output(o)) {
                Some(Source::Pre(k)) => {
                    uses.pre = true;
                    let k = index(*k);
                    self.statements.push(quote!(#target = pre[#k];));
                }
                Some(Source::Local) => {}
                None => self.statements.push(quote!(#target = 0.0;)),
            }
        }
    }
}

/// Operands joined by `+` or `*`, folded by hand: `#(#xs)**` in quote is not a product.
fn join(add: bool, items: Vec<TokenStream>) -> Option<TokenStream> {
    items.into_iter().reduce(|acc, e| {
        if add {
            quote!(#acc + #e)
        } else {
            quote!(#acc * #e)
        }
    })
}
