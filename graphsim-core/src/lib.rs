//! graphsim-core: linear graphs of multi-domain physical systems.
//!
//! A model ([`Model`]) is read from a TOML file ([`format`]) or built in Rust
//! ([`ModelBuilder`]); [`check`] validates it and gives a [`Graph`] with a normal (or
//! user-pinned) [`Tree`] and the fundamental cutset and circuit matrices
//! ([`FundamentalMatrices`]) that the branch-chord formulation starts from.
//!
//! This crate never links symbolica: what it knows of expressions is their syntax and
//! the names they use.

pub mod check;
pub mod diagnostic;
pub mod domain;
pub mod draw;
pub mod equations;
pub mod expr;
pub mod families;
pub mod fmi;
pub mod format;
pub mod graph;
pub mod limits;
pub mod mathml;
pub mod matrices;
pub mod model;
pub mod sim;
pub mod states;
pub mod suggest;
pub mod tree;
pub mod units;
pub mod vocabulary;

pub use check::{
    CheckOptions, Report, can_name_a_parameter, check, check_with, closest, is_safe_model_name,
};
pub use diagnostic::{Diagnostic, Location, Place, Severity, SourceMap};
pub use domain::{Domain, DomainRegistry, DomainTaken, Variable, VariableKind, builtin_domains};
pub use format::{
    Loaded, Resolver, SavedEquationsError, parse_model, parse_model_with, parse_saved_equations,
    read_model_file, read_model_file_within, read_saved_equations, saved_equations,
    write_atomically, write_model,
};
pub use graph::{Component, Graph};
pub use limits::{LimitError, Limits, OverLimit};
pub use matrices::{FundamentalMatrices, SignedMatrix};
pub use model::*;
pub use states::{Mode, State};
pub use tree::Tree;

/// Includes a simulator that `graphsim_codegen::Builder` generated into `OUT_DIR`, as
/// a module, with the lint allowances its code needs:
///
/// ```ignore
/// graphsim_core::include_simulator!(pub mod dc_motor);                     // dc_motor.rs
/// graphsim_core::include_simulator!(pub mod ladder = "rc_ladder_300");     // rc_ladder_300.rs
/// ```
///
/// Inside a module of your own, `graphsim_core::include_simulator!("dc_motor");` brings
/// the simulator's items into it.
#[macro_export]
macro_rules! include_simulator {
    ($(#[$attr:meta])* $vis:vis mod $module:ident) => {
        $crate::include_simulator!($(#[$attr])* $vis mod $module = stringify!($module));
    };
    ($(#[$attr:meta])* $vis:vis mod $module:ident = $name:expr) => {
        $(#[$attr])*
        $vis mod $module {
            $crate::include_simulator!($name);
        }
    };
    ($name:expr) => {
        // Statements keep the tape's order, which keeps generated and interpreted runs
        // bit-identical: clippy's rewrites of `x = a + b + x` would reorder the sums.
        #[allow(clippy::assign_op_pattern, clippy::single_match, clippy::match_single_binding)]
        mod generated {
            include!(concat!(env!("OUT_DIR"), "/", $name, ".rs"));
        }
        pub use generated::*;
    };
}

/// The README's Rust examples, compiled and run as doctests so they stay true.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
struct ReadmeDoctests;
