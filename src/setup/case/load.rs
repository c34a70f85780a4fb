//! Loading a case: from text (or a file) to a validated [`Case`], every refusal a
//! [`CaseError`] with the origin, the line and the dotted key.

use std::path::{Path, PathBuf};

use toml_edit::ImDocument;

use super::spans::{backquoted_after, line_of, one_line, path_at, span_of_key};
use super::types::Case;

/// Why a case file was refused. Every variant but [`CaseError::Io`] carries the file name
/// (`origin`), the 1-based line and, where one is known, the dotted key.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{}: cannot read case file: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{origin}:{line}: TOML syntax error: {message}")]
    Syntax {
        origin: String,
        line: usize,
        message: String,
    },
    /// Valid TOML that does not fit the schema: unknown key, missing key, wrong type,
    /// unknown variant. `message` is the deserialiser's (e.g. "missing field `density`").
    #[error("{origin}:{line}: {key}: {message}")]
    Schema {
        origin: String,
        line: usize,
        key: String,
        message: String,
    },
    /// A value that fits the schema but makes no sense ([`Case::validate`]).
    #[error("{origin}:{line}: {key} {reason}")]
    Invalid {
        origin: String,
        line: usize,
        key: String,
        reason: String,
    },
}

impl CaseError {
    /// The 1-based line the error points at (`None` for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            CaseError::Io { .. } => None,
            CaseError::Syntax { line, .. }
            | CaseError::Schema { line, .. }
            | CaseError::Invalid { line, .. } => Some(*line),
        }
    }

    /// The dotted key the error is about, e.g. `geometry.flaws[1].length`, where known.
    pub fn key(&self) -> Option<&str> {
        match self {
            CaseError::Schema { key, .. } | CaseError::Invalid { key, .. } => Some(key),
            CaseError::Io { .. } | CaseError::Syntax { .. } => None,
        }
    }
}

impl Case {
    /// Parse and validate a case from TOML text. `origin` names the text in messages
    /// (usually the file name). Every error carries `origin`, the line and the dotted key.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Case, CaseError> {
        let doc = ImDocument::parse(text).map_err(|e| CaseError::Syntax {
            origin: origin.to_string(),
            line: line_of(text, e.span().map_or(0, |r| r.start)),
            message: one_line(e.message()),
        })?;
        let case: Case = toml::from_str(text).map_err(|e| {
            let pos = e.span().map_or(0, |r| r.start);
            let message = one_line(e.message());
            // A missing key is reported at its table's span: find that table and name
            // the key in it.
            let missing = backquoted_after(&message, "missing field `");
            let mut key = path_at(doc.as_table(), pos, missing.is_some());
            if let Some(field) = missing {
                if !key.is_empty() {
                    key.push('.');
                }
                key.push_str(field);
            }
            if key.is_empty() {
                key.push_str("(top level)");
            }
            CaseError::Schema {
                origin: origin.to_string(),
                line: line_of(text, pos),
                key,
                message,
            }
        })?;
        case.validate().map_err(|inv| CaseError::Invalid {
            origin: origin.to_string(),
            line: line_of(
                text,
                span_of_key(doc.as_table(), &inv.key).map_or(0, |r| r.start),
            ),
            key: inv.key,
            reason: inv.reason,
        })?;
        Ok(case)
    }

    /// Read, parse and validate a case file. I/O errors name the path; the others carry
    /// the path as their `origin`.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Case::from_toml_str(&text, &path.display().to_string())
    }
}
