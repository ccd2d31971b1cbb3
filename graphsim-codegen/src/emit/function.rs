//! One tape as a function, split into parts where it is long.

use super::format_items;
use super::names::{argument, index};
use super::tape::{Hoisted, Inputs, Uses, body};
use crate::CodegenError;
use graphsim_core::equations::Tape;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// A tape function with more statements than this is split into parts that share their
/// temporaries through a scratch buffer, which keeps rustc's time linear in the model.
pub(super) const STATEMENTS_PER_FUNCTION: usize = 400;

/// What a tape function is called and what it writes.
pub(super) struct Signature {
    pub(super) name: proc_macro2::Ident,
    pub(super) doc: String,
    /// States, inputs, parameters.
    pub(super) sizes: [usize; 3],
    /// The arrays its statements write, each with its length (`out` of 12 becomes
    /// `out: &mut [f64; 12]`).
    pub(super) outputs: Vec<(&'static str, usize)>,
}

impl Signature {
    /// The output parameters; `_`-prefixed where the function writes nothing there,
    /// when `mark_unused` (a short function's own arguments).
    fn output_parameters(&self, mark_unused: bool) -> TokenStream {
        let parameters = self.outputs.iter().map(|&(name, count)| {
            let ident = argument(!mark_unused || count > 0, name);
            let count = index(count);
            quote!(#ident: &mut [f64; #count])
        });
        quote!(#(#parameters),*)
    }

    /// The output arrays as the arguments of a call.
    fn output_arguments(&self) -> TokenStream {
        let names = self
            .outputs
            .iter()
            .map(|&(name, _)| format_ident!("{}", name));
        quote!(#(#names),*)
    }
}

/// One tape as a function `name(t, q, qdot, u, p, pre, <outputs>, tmp)`. A short tape
/// keeps its temporaries in a local array (registers, in the end) and ignores `tmp`; a
/// long one is split into parts that pass them on through `tmp`, sized by
/// [`Emitted::temps`].
pub(super) struct Emitted {
    /// The function's formatted source, or the emitter's syntax error.
    pub(super) text: Result<String, CodegenError>,
    /// How many scratch values a caller's `tmp` must hold (0 for a short tape).
    pub(super) temps: usize,
}

fn tape_function(sig: &Signature, statements: Vec<TokenStream>, uses: &Uses) -> Emitted {
    let Signature { name, doc, .. } = sig;
    let [n, nu, np] = sig.sizes.map(index);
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
        let outputs = sig.output_parameters(true);
        let tokens = quote! {
            #[doc = #doc]
            #[allow(clippy::too_many_arguments)]
            fn #name(#t: f64, #q: &[f64; #n], #qdot: &[f64; #n], #u: &[f64; #nu], #p: &[f64; #np], #pre: &[f64; PRE], #outputs, _tmp: &mut [f64]) {
                #local
                #(#statements)*
            }
        };
        return Emitted {
            text: format_items(tokens),
            temps: 0,
        };
    }
    let count = index(temps.max(1));
    let (outputs, output_names) = (sig.output_parameters(false), sig.output_arguments());
    let part_names: Vec<_> = (0..statements.len().div_ceil(STATEMENTS_PER_FUNCTION))
        .map(|k| format_ident!("{}_part{}", name, k))
        .collect();
    let mut text = format_items(quote! {
        #[doc = #doc]
        #[allow(clippy::too_many_arguments, unused_variables)]
        fn #name(t: f64, q: &[f64; #n], qdot: &[f64; #n], u: &[f64; #nu], p: &[f64; #np], pre: &[f64; PRE], #outputs, tmp: &mut [f64]) {
            let Some(Ok(tmp)) = tmp.get_mut(..#count).map(<&mut [f64; #count]>::try_from) else {
                return;
            };
            #(#part_names(t, q, qdot, u, p, pre, #output_names, tmp);)*
        }
    });
    // Each part is formatted, and its statements dropped, as soon as it is made: the
    // syntax tree of a whole long tape at once is most of code generation's peak memory
    // at 10,000 stages.
    let mut statements = statements.into_iter();
    for part in &part_names {
        let chunk = statements.by_ref().take(STATEMENTS_PER_FUNCTION);
        let tokens = quote! {
            #[allow(clippy::too_many_arguments, unused_variables)]
            #[inline(never)]
            fn #part(t: f64, q: &[f64; #n], qdot: &[f64; #n], u: &[f64; #nu], p: &[f64; #np], pre: &[f64; PRE], #outputs, tmp: &mut [f64; #count]) {
                #(#chunk)*
            }
        };
        text = text.and_then(|mut text| {
            text.push_str(&format_items(tokens)?);
            Ok(text)
        });
    }
    Emitted {
        text,
        temps: temps.max(1),
    }
}

/// A mode tape's statements, written through `output`, as a tape function.
pub(super) fn mode_tape(
    sig: &Signature,
    tape: &Tape,
    layout: graphsim_core::equations::Layout,
    output: &dyn Fn(usize) -> TokenStream,
    hoisted: &mut Hoisted,
) -> Emitted {
    let mut uses = Uses::default();
    let statements = body(tape, Inputs::Mode(layout), output, Some(hoisted), &mut uses);
    tape_function(sig, statements, &uses)
}
