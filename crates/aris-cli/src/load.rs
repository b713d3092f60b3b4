//! Reading a model file and rendering its errors with file, line, column and the line itself.

use std::fmt;
use std::path::{Path, PathBuf};

use aris::config::Model;
use aris::error::line_col;

/// A model file that could not be read or is at fault, rendered like a compiler diagnostic.
#[derive(Debug)]
pub struct FileError {
    pub path: PathBuf,
    pub message: String,
    /// (line, column, the source line) where the file is at fault.
    pub at: Option<(usize, usize, String)>,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.at {
            Some((line, col, text)) => {
                writeln!(f, "{}:{line}:{col}: {}", self.path.display(), self.message)?;
                let gutter = line.to_string().len();
                writeln!(f, "{:gutter$} |", "")?;
                writeln!(f, "{line} | {text}")?;
                write!(f, "{:gutter$} | {:>col$}", "", "^")
            }
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for FileError {}

/// Reads and validates a model file (and the files it names, relative to it).
pub fn load(path: &Path) -> Result<Model, FileError> {
    load_with_source(path).map(|(m, _)| m)
}

/// The resolver of the files a model names (`[fuselage] modes_from`, `[matrices]` files):
/// paths relative to the model file's directory.
pub fn resolver(path: &Path) -> impl Fn(&str) -> Result<Vec<u8>, String> + '_ {
    let dir = path.parent().unwrap_or(Path::new(""));
    move |name: &str| {
        let p = dir.join(name);
        std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    }
}

/// Reads and validates a model file; also returns its text.
pub fn load_with_source(path: &Path) -> Result<(Model, String), FileError> {
    let source = std::fs::read_to_string(path).map_err(|e| FileError {
        path: path.to_path_buf(),
        message: format!("cannot read the model file: {e}"),
        at: None,
    })?;
    crate::write::protect(path);
    let resolve = resolver(path);
    let model = Model::from_toml_with(&source, &resolve).map_err(|e| {
        let at = e.span().map(|span| {
            let (line, col) = line_col(&source, span.start);
            let text = source.lines().nth(line - 1).unwrap_or("").to_string();
            (line, col, text)
        });
        FileError {
            path: path.to_path_buf(),
            message: e.to_string(),
            at,
        }
    })?;
    Ok((model, source))
}
