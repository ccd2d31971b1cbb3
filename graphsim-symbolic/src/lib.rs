//! Symbolic derivation of per-mode governing equations from a checked graph. Its
//! issue (the symbolic derivation) fills it; until then it holds nothing.
