//! Console messages of the commands: the iteration table, progress notes and summaries.
//! Messages go to a swappable writer (stderr by default) so that tests can capture them.

use std::io::Write;
use std::sync::{Arc, Mutex};

/// Where console messages go (stderr unless quiet); tests can capture them with
/// [`Console::capture`] or [`Console::with_writer`].
pub struct Console {
    quiet: bool,
    out: Mutex<Box<dyn Write + Send>>,
}

impl Console {
    /// A console that prints to stderr unless `quiet`.
    pub fn new(quiet: bool) -> Self {
        Self::with_writer(quiet, Box::new(std::io::stderr()))
    }

    /// A console that writes its lines to `out` unless `quiet`.
    pub fn with_writer(quiet: bool, out: Box<dyn Write + Send>) -> Self {
        Self {
            quiet,
            out: Mutex::new(out),
        }
    }

    /// A console writing into a shared buffer, and the buffer (for tests).
    pub fn capture() -> (Self, Arc<Mutex<Vec<u8>>>) {
        let buf = Arc::new(Mutex::new(Vec::new()));
        (
            Self::with_writer(false, Box::new(SharedBuffer(Arc::clone(&buf)))),
            buf,
        )
    }

    /// Prints one line. A console that cannot be written to (a closed stderr) drops the
    /// line: messages never end a run.
    pub fn line(&self, text: &str) {
        if self.quiet {
            return;
        }
        let mut out = match self.out.lock() {
            Ok(g) => g,
            Err(poisoned) => poisoned.into_inner(),
        };
        let _ = writeln!(out, "{text}");
        let _ = out.flush();
    }
}

/// A writer appending to a shared byte buffer.
struct SharedBuffer(Arc<Mutex<Vec<u8>>>);

impl Write for SharedBuffer {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        match self.0.lock() {
            Ok(mut b) => b.extend_from_slice(bytes),
            Err(poisoned) => poisoned.into_inner().extend_from_slice(bytes),
        }
        Ok(bytes.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
