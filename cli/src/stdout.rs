//! The commands' printing to standard output, which survives a closed pipe or a full disk:
//! `say!` (for `println!`) and `say_text` (for `print!`) stop writing at the first failure and
//! remember it, the command goes on (its files are written whole), and `main` reports the
//! failure and exits with 1 ([`failure`]). A panicking `println!` would instead lose what the
//! command had not yet flushed.

use std::io::Write;
use std::sync::Mutex;

/// The first failure to write to standard output, if any.
static FAILED: Mutex<Option<String>> = Mutex::new(None);

/// Writes `text` to standard output unless an earlier write failed; a failure is kept for
/// [`failure`].
pub fn say_text(text: &str) {
    let mut failed = FAILED.lock().unwrap_or_else(|p| p.into_inner());
    if failed.is_some() {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        *failed = Some(e.to_string());
    }
}

/// Why standard output could not be written, if it could not.
pub fn failure() -> Option<String> {
    FAILED.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

/// `println!` through [`say_text`].
#[macro_export]
macro_rules! say {
    () => {
        $crate::stdout::say_text("\n")
    };
    ($($arg:tt)*) => {
        $crate::stdout::say_text(&format!("{}\n", format_args!($($arg)*)))
    };
}
