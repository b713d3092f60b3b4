//! Standard output that reports its errors instead of panicking (as `println!` does).
//!
//! Every line goes to the locked stdout and a failure becomes a [`StdoutError`]; `main` turns
//! a broken pipe (`aris … | head`) into a quiet exit with status 0, and any other failure
//! (a full disk) into `error: cannot write to standard output: …` with status 1.

use std::fmt;
use std::io::{self, BufWriter, Write};

use anyhow::Result;
use serde::Serialize;

/// Standard output could not be written.
#[derive(Debug)]
pub struct StdoutError(pub io::Error);

impl fmt::Display for StdoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot write to standard output: {}", self.0)
    }
}

impl std::error::Error for StdoutError {}

impl StdoutError {
    /// The reader went away (`| head`): not an error worth a message.
    pub fn is_broken_pipe(&self) -> bool {
        self.0.kind() == io::ErrorKind::BrokenPipe
    }
}

fn failed(e: io::Error) -> anyhow::Error {
    StdoutError(e).into()
}

/// Writes one line (used by [`outln!`](crate::outln)).
pub fn line(args: fmt::Arguments) -> Result<()> {
    let mut o = io::stdout().lock();
    o.write_fmt(args)
        .and_then(|()| o.write_all(b"\n"))
        .map_err(failed)
}

/// Streams `value` as pretty JSON (the layout of `serde_json::to_string_pretty`) and a newline,
/// without building the text in memory.
pub fn json<T: Serialize + ?Sized>(value: &T) -> Result<()> {
    let mut w = BufWriter::with_capacity(1 << 16, io::stdout().lock());
    serde_json::to_writer_pretty(&mut w, value).map_err(|e| {
        if e.is_io() {
            failed(io::Error::from(e))
        } else {
            anyhow::Error::from(e).context("cannot format the JSON")
        }
    })?;
    w.write_all(b"\n").and_then(|()| w.flush()).map_err(failed)
}

/// Runs a writer on standard output (buffered), its failures as [`StdoutError`] (so a closed
/// pipe ends the run quietly); used by the streamed writers of `emit.rs`.
pub fn stream(fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<()> {
    let mut w = BufWriter::with_capacity(1 << 16, io::stdout().lock());
    fill(&mut w).and_then(|()| w.flush()).map_err(failed)
}

/// Flushes standard output at the end of a run.
pub fn flush() -> Result<()> {
    io::stdout().flush().map_err(failed)
}

/// `println!` that returns a [`StdoutError`] from the enclosing function instead of panicking.
#[macro_export]
macro_rules! outln {
    () => {
        $crate::out::line(format_args!(""))?
    };
    ($($arg:tt)*) => {
        $crate::out::line(format_args!($($arg)*))?
    };
}
