//! Ctrl-C: the first press asks the running job to stop between frames (it
//! then removes its partial outputs); a second press exits at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use innermouth::pipeline::CancelFlag;

/// A flag set on Ctrl-C (the handler is installed on first use).
pub fn flag() -> CancelFlag {
    let flag: CancelFlag = Arc::new(AtomicBool::new(false));
    let f = Arc::clone(&flag);
    let installed = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninnermouth: stopping (Ctrl-C again to quit at once)");
    });
    if let Err(e) = installed {
        eprintln!("innermouth: warning: Ctrl-C handler not installed: {e}");
    }
    flag
}
