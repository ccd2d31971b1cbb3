//! Names and literals in generated code.

use crate::CodegenError;
use graphsim_core::Model;
use graphsim_core::equations::Equations;
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

/// A number as a Rust literal (non-finite values as `f64`'s constants).
pub(super) fn literal(x: f64) -> TokenStream {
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

/// An index or a length as an unsuffixed literal.
pub(super) fn index(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

/// An operand as a method receiver: only a negative literal needs parentheses.
pub(super) fn receiver(x: TokenStream) -> TokenStream {
    if x.to_string().starts_with('-') {
        quote!((#x))
    } else {
        x
    }
}

/// A function argument, `_`-prefixed where the body does not read it.
pub(super) fn argument(used: bool, name: &str) -> proc_macro2::Ident {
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

/// Refuses names that would not make valid Rust: [`field`] and the module's documentation
/// trust what passes here.
pub(super) fn check_names(equations: &Equations, model: &Model) -> Result<(), CodegenError> {
    let refuse = |what, name: &str, why| {
        Err(CodegenError::Name {
            what,
            name: name.to_owned(),
            why,
        })
    };
    if !graphsim_core::is_safe_model_name(&model.name) {
        return refuse(
            "the model name",
            &model.name,
            "names are letters, digits, `_` and `-`",
        );
    }
    let mut fields = std::collections::HashMap::new();
    for p in &equations.parameters {
        let qualified = graphsim_core::expr::is_qualified_name(&p.name);
        if !(graphsim_core::can_name_a_parameter(&p.name) || qualified && p.name.contains('.')) {
            return refuse(
                "parameter",
                &p.name,
                "it is not an identifier, or is one Rust keeps even as a raw identifier",
            );
        }
        if let Some(other) = fields.insert(field_name(&p.name), p.name.as_str()) {
            let why = if other == p.name {
                "two parameters have this name"
            } else {
                "another parameter's name becomes the same field of `Params` (a component's `a.b` is the field `a__b`); rename one"
            };
            return refuse("parameter", &p.name, why);
        }
    }
    Ok(())
}

/// A parameter's name as the text of its field: a component's part with `.` as `__` and
/// an array's index `[3]` as `_3` (`stage[3].R` is `stage_3__R`). Two names that would
/// become one field are refused by [`check_names`].
fn field_name(name: &str) -> String {
    if !name.contains('.') {
        return name.to_owned();
    }
    name.replace('.', "__").replace('[', "_").replace(']', "")
}

/// A parameter's name as a field of `Params`.
pub(super) fn field(name: &str) -> proc_macro2::Ident {
    if KEYWORDS.contains(&name) {
        format_ident!("r#{}", name)
    } else {
        format_ident!("{}", field_name(name))
    }
}
