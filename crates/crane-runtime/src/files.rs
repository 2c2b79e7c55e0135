//! Input files and what is wrong with them: one error type for every file the programs read
//! (an experiment, a log, a crane description), and one bounded reader.

use std::fmt;
use std::io::Read as _;
use std::path::Path;

/// A file that could not be used: the file, the 1-based line, the key or the column where known,
/// and why.
#[derive(Clone, Debug, PartialEq)]
pub struct FileError {
    /// The file as given (or `<builtin>`).
    pub file: String,
    /// 1-based line, when known (a CSV file's header is line 1).
    pub line: Option<usize>,
    /// The dotted key of a TOML file (`crane.x.inertia`), when known.
    pub key: Option<String>,
    /// The column of a CSV file, when known.
    pub column: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl FileError {
    /// An error of the file as a whole.
    pub fn new(file: &str, message: impl Into<String>) -> Self {
        FileError { file: file.to_string(), line: None, key: None, column: None, message: message.into() }
    }
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "`{k}`: ")?;
        }
        if let Some(c) = &self.column {
            write!(f, "column `{c}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for FileError {}

/// The bytes of `path`, at most `max_bytes` of them; `what` says in the error what the file was
/// meant to be (`an experiment file`, `a log`).
pub fn read_bytes(path: &Path, max_bytes: u64, what: &str) -> Result<Vec<u8>, FileError> {
    let file = path.display().to_string();
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(max_bytes + 1).read_to_end(&mut bytes))
        .map_err(|e| FileError::new(&file, format!("cannot read: {e}")))?;
    if bytes.len() as u64 > max_bytes {
        return Err(FileError::new(&file, format!("larger than {max_bytes} bytes: not {what}")));
    }
    Ok(bytes)
}
