//! Writing to the terminal without ever panicking. `eprintln!` panics when
//! stderr is a closed pipe (`harness run … 2>&1 | head -c 1`); from an FMU's
//! logger callback that panic would unwind through C into the FMU. Lines
//! go through [`say`] and [`say_out`] instead: a failed write is dropped,
//! and a broken pipe marks the output as closed, which ends a run after the
//! running step as SIGINT does ([`output_closed`]).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static CLOSED: AtomicBool = AtomicBool::new(false);

fn write_line(mut w: impl Write, line: std::fmt::Arguments<'_>) {
    if let Err(e) = writeln!(w, "{line}").and_then(|()| w.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            CLOSED.store(true, Ordering::Relaxed);
        }
    }
}

/// One line on stderr; a write that fails is dropped.
pub fn say(line: std::fmt::Arguments<'_>) {
    write_line(std::io::stderr().lock(), line);
}

/// One line on stdout; a write that fails is dropped.
pub fn say_out(line: std::fmt::Arguments<'_>) {
    write_line(std::io::stdout().lock(), line);
}

/// Whether stdout or stderr turned out to be a closed pipe: nobody reads
/// what the run says any more, so it should stop.
pub fn output_closed() -> bool {
    CLOSED.load(Ordering::Relaxed)
}

/// `eprintln!` that never panics (see the module documentation).
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::console::say(format_args!($($t)*)) };
}

/// `println!` that never panics (see the module documentation).
#[macro_export]
macro_rules! say_out {
    ($($t:tt)*) => { $crate::console::say_out(format_args!($($t)*)) };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A writer whose reader has gone.
    struct Closed;
    impl Write for Closed {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::ErrorKind::BrokenPipe.into())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_closed_pipe_is_noted_not_panicked_on() {
        write_line(Closed, format_args!("lost"));
        assert!(output_closed());
    }
}
