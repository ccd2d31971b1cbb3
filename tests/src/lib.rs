//! Workspace-level end-to-end tests of graphsim live in `tests/tests/`; this library is empty.
