//! A panic on the symbolica worker comes back as a typed error that names what was being
//! derived; Rust's hook would print it first, with a note about backtraces, on the user's
//! terminal or notebook. A front end installs this hook once, at its start.

/// Keeps the panic hook quiet on the symbolica worker's thread unless `show_backtraces`
/// (the front end read `RUST_BACKTRACE`); a panic anywhere else is printed as before.
pub fn quiet_worker_panics(show_backtraces: bool) {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let on_worker = std::thread::current().name() == Some(graphsim_symbolic::WORKER_THREAD);
        if show_backtraces || !on_worker {
            default(info);
        }
    }));
}
