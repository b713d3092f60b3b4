//! Errors the API returns: an HTTP status and the text the CLI would print for the same fault
//! (a file error as `FILE:LINE:COL: message` with the source line and a caret, as the CLI's
//! `load.rs` renders it), also as structured fields (file, key, line, column) for the page.

use std::path::Path;

use aris::error::line_col;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// A fault of the model file (or of a value put into it), located like the CLI locates it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileError {
    /// The file as given on the command line.
    pub file: String,
    /// The TOML key at fault, when the library names one.
    pub key: Option<String>,
    /// 1-based line and column of the value at fault.
    pub line: Option<usize>,
    /// See `line`.
    pub column: Option<usize>,
    /// The library's message (`aris::Error`'s text).
    pub message: String,
    /// The whole diagnostic as the CLI prints it (after `error: `).
    pub text: String,
}

impl FileError {
    /// Renders a library error against the file's text.
    pub fn from_library(file: &Path, source: &str, e: &aris::Error) -> Self {
        let message = e.to_string();
        let key = match e {
            aris::Error::InvalidParameter { key, .. }
            | aris::Error::MissingParameter { key, .. } => Some(key.clone()),
            _ => None,
        };
        let shown = file.display().to_string();
        match e.span() {
            Some(span) => {
                let (line, col) = line_col(source, span.start);
                let src = source.lines().nth(line - 1).unwrap_or("");
                let gutter = line.to_string().len();
                let text = format!(
                    "{shown}:{line}:{col}: {message}\n{:gutter$} |\n{line} | {src}\n{:gutter$} | {:>col$}",
                    "", "", "^"
                );
                Self {
                    file: shown,
                    key,
                    line: Some(line),
                    column: Some(col),
                    message,
                    text,
                }
            }
            None => Self {
                text: format!("{shown}: {message}"),
                file: shown,
                key,
                line: None,
                column: None,
                message,
            },
        }
    }

    /// A file that cannot be read at all.
    pub fn unreadable(file: &Path, why: &str) -> Self {
        let shown = file.display().to_string();
        Self {
            text: format!("{shown}: cannot read the model file: {why}"),
            message: format!("cannot read the model file: {why}"),
            file: shown,
            key: None,
            line: None,
            column: None,
        }
    }
}

/// An API failure: status and body `{ "error": text, "file_error": {…}? }`.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// The message.
    pub message: String,
    /// The located file error, when there is one (boxed: keeps `Result<_, ApiError>` small).
    pub file_error: Option<Box<FileError>>,
}

impl ApiError {
    /// 400: the request is malformed (unknown parameter, non-number, bad name).
    pub fn bad_request(message: String) -> Self {
        Self {
            status: StatusCode::BAD_REQUEST,
            message,
            file_error: None,
        }
    }

    /// 422: a value the file's validation refuses (outside its physical range, …).
    pub fn invalid(e: FileError) -> Self {
        Self {
            status: StatusCode::UNPROCESSABLE_ENTITY,
            message: e.text.clone(),
            file_error: Some(Box::new(e)),
        }
    }

    /// 409: the file on disk is invalid right now; nothing can be evaluated until it is fixed.
    pub fn file_invalid(e: FileError) -> Self {
        Self {
            status: StatusCode::CONFLICT,
            message: e.text.clone(),
            file_error: Some(Box::new(e)),
        }
    }

    /// 422: the analysis refused the design (singular, untrusted) with the library's reason.
    pub fn analysis(message: String) -> Self {
        Self {
            status: StatusCode::UNPROCESSABLE_ENTITY,
            message,
            file_error: None,
        }
    }

    /// 403: a path outside the model's directory, or overwriting without being asked.
    pub fn forbidden(message: String) -> Self {
        Self {
            status: StatusCode::FORBIDDEN,
            message,
            file_error: None,
        }
    }

    /// 500: writing a file failed.
    pub fn internal(message: String) -> Self {
        Self {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message,
            file_error: None,
        }
    }
}

#[derive(Serialize)]
struct Body<'a> {
    error: &'a str,
    file_error: &'a Option<Box<FileError>>,
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = Body {
            error: &self.message,
            file_error: &self.file_error,
        };
        (self.status, axum::Json(body)).into_response()
    }
}
