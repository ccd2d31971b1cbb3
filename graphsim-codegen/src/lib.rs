//! Rust code generation from the equations IR, with a build-script API. Its issue
//! (code generation and simulation) fills it; until then it holds nothing.
