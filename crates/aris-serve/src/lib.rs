//! # aris-serve — a local web studio for one model file
//!
//! `aris serve FILE` opens a page that shows a model's parameters as sliders and number
//! fields and redraws, while a slider moves, what the library computes for those values: the
//! transmissibility (amplitude and phase, 2000-point sweep) with the antiresonance, the
//! resonance and the rotor harmonics marked, each isolator's tuning (the model's zero beside
//! the paper's Eqs. 2/3 or 5/6 with their numbers), and a steady-state time history. The page
//! does no physics: it sends values and draws the returned [`studio::Evaluation`].
//!
//! ## Endpoints ([`app`])
//!
//! | route | what |
//! |---|---|
//! | `GET /` | the page (maud), uPlot embedded (`/assets/uPlot.iife.min.js`, `/assets/uPlot.min.css`) |
//! | `GET /api/model` | [`studio::ModelView`]: parameters, units, slider ranges, default sweep and rotor |
//! | `GET /api/status` | `{version, error}`: the file's version (bumped when the file on disk changes) and its error, if it is invalid now |
//! | `POST /api/evaluate` | [`studio::EvalRequest`] → [`studio::Evaluation`] |
//! | `POST /api/save` | [`SaveRequest`]: the changed values written into a copy of the file (comments kept) in the model's directory |
//!
//! ## Bad input
//!
//! A value the file's validation refuses (outside its physical range): 422 with the CLI's
//! text for that file (`FILE:LINE:COL: message`, the line and a caret); a non-number or an
//! unknown parameter path: 400 with the library's message (unknown paths list the valid ones,
//! closest first); a save-as name outside the model's directory (separators, `..`, a symlink
//! leading out): 403; overwriting the model file or an existing file without `overwrite`:
//! 403; a body over [`BODY_LIMIT`]: 413; a body not declared `application/json`: 415 (so
//! another site's page cannot post here without a CORS preflight, which is never granted); a
//! request whose `Host` header names a host other than `localhost` or an IP address: 403 (a
//! page on another site that rebinds its own domain name to 127.0.0.1 — "DNS rebinding" — sends
//! its own name as the host, so it cannot read the model or drive the studio; see
//! [`host_allowed`]). The file on disk is only ever read, except by an
//! explicit save-as. While the file is invalid, `/api/evaluate` answers 409 with its error.
//!
//! ## Watching the file
//!
//! A task polls the file's modification time and length every [`POLL`] (one `stat` per poll;
//! a changed file is read, at most [`MAX_FILE_BYTES`], and validated), so editing it in an
//! editor updates the page, and an invalid edit shows its error until it is fixed.
#![deny(missing_docs)]

pub mod edit;
pub mod error;
mod page;
pub mod ranges;
pub mod studio;

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};
use std::time::{Duration, SystemTime};

use aris::params::ParameterSpace;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use crate::error::{ApiError, FileError};
use crate::studio::{EvalRequest, Evaluation, ModelView};

/// Largest request body accepted, bytes (64 KiB); larger ones get 413.
pub const BODY_LIMIT: usize = 64 * 1024;
/// How often the file on disk is checked for changes.
pub const POLL: Duration = Duration::from_millis(500);
/// Largest model file read, bytes.
pub const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// The model file as last read.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// Its text.
    pub source: String,
    /// The parsed file, or its error.
    pub space: Result<ParameterSpace, FileError>,
    /// Bumped on every change seen on disk.
    pub version: u64,
    stamp: Option<(SystemTime, u64)>,
}

/// Shared state of the server: the model file and its directory.
#[derive(Debug)]
pub struct AppState {
    /// The file as given (shown in messages, as the CLI shows it).
    pub shown: PathBuf,
    /// Its canonical path.
    pub path: PathBuf,
    /// Its canonical directory: the only place save-as writes to.
    pub dir: PathBuf,
    loaded: RwLock<Loaded>,
}

fn stamp(path: &Path) -> Option<(SystemTime, u64)> {
    let m = std::fs::metadata(path).ok()?;
    Some((m.modified().ok()?, m.len()))
}

fn read_model(shown: &Path, path: &Path) -> (String, Result<ParameterSpace, FileError>) {
    let source = match std::fs::metadata(path) {
        Ok(m) if m.len() > MAX_FILE_BYTES => Err(format!(
            "{} bytes, above the {MAX_FILE_BYTES}-byte limit",
            m.len()
        )),
        Ok(_) => std::fs::read_to_string(path).map_err(|e| e.to_string()),
        Err(e) => Err(e.to_string()),
    };
    let source = match source {
        Ok(s) => s,
        Err(why) => return (String::new(), Err(FileError::unreadable(shown, &why))),
    };
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let resolve = move |name: &str| {
        let p = dir.join(name);
        std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    };
    let space = ParameterSpace::from_toml_with(&source, &resolve)
        .map_err(|e| FileError::from_library(shown, &source, &e));
    (source, space)
}

impl AppState {
    /// Reads the model file. Only an unreadable path is an error here; an invalid file is
    /// served with its error shown.
    pub fn open(file: &Path) -> Result<Self, String> {
        let path = file
            .canonicalize()
            .map_err(|e| format!("{}: cannot read the model file: {e}", file.display()))?;
        if !path.is_file() {
            return Err(format!("{}: not a regular file", file.display()));
        }
        let dir = path
            .parent()
            .ok_or_else(|| format!("{}: has no directory", file.display()))?
            .to_path_buf();
        let st = stamp(&path);
        let (source, space) = read_model(file, &path);
        Ok(Self {
            shown: file.to_path_buf(),
            path,
            dir,
            loaded: RwLock::new(Loaded {
                source,
                space,
                version: 1,
                stamp: st,
            }),
        })
    }

    /// The file as last read.
    pub fn loaded(&self) -> Loaded {
        self.loaded
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// Re-reads the file if its modification time or length changed; returns whether it did.
    pub fn refresh(&self) -> bool {
        let st = stamp(&self.path);
        if st == self.loaded.read().unwrap_or_else(|p| p.into_inner()).stamp {
            return false;
        }
        let (source, space) = read_model(&self.shown, &self.path);
        let mut l = self.loaded.write().unwrap_or_else(|p| p.into_inner());
        l.source = source;
        l.space = space;
        l.stamp = st;
        l.version += 1;
        true
    }
}

/// `POST /api/save`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaveRequest {
    /// A file name in the model's directory, ending in `.toml` (no separators).
    pub name: String,
    /// Parameter path → value, as for `/api/evaluate`.
    #[serde(default)]
    pub values: std::collections::BTreeMap<String, serde_json::Value>,
    /// Replace an existing file (also the model file itself). Default false.
    #[serde(default)]
    pub overwrite: bool,
}

/// `POST /api/save`'s answer.
#[derive(Debug, Clone, Serialize)]
pub struct Saved {
    /// The written file's path.
    pub path: String,
    /// How many values were changed.
    pub changed: usize,
}

/// `GET /api/status`'s answer.
#[derive(Debug, Clone, Serialize)]
pub struct Status {
    /// The file's version.
    pub version: u64,
    /// Its error, while it is invalid.
    pub error: Option<FileError>,
}

/// The application: every route over `state` (tests call it through tower's `oneshot`).
pub fn app(state: Arc<AppState>) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/assets/{name}", get(asset))
        .route("/api/model", get(model))
        .route("/api/status", get(status))
        .route("/api/evaluate", post(evaluate))
        .route("/api/save", post(save))
        .fallback(|| async { (StatusCode::NOT_FOUND, "not found") })
        .layer(axum::middleware::from_fn(check_host))
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .with_state(state)
}

/// Whether a request's `Host` header value may reach the studio: `localhost` (any case, an
/// optional trailing dot) or an IP address literal (`127.0.0.1`, `[::1]`, the address of a
/// `--host` the user chose), each with an optional port. Any other name is what a
/// DNS-rebinding page sends (its own domain, resolved to this machine), so it is refused.
pub fn host_allowed(host: &str) -> bool {
    let name = if let Some(rest) = host.strip_prefix('[') {
        // [v6]:port
        match rest.split_once(']') {
            Some((v6, port)) if port.is_empty() || port.starts_with(':') => {
                return v6.parse::<std::net::Ipv6Addr>().is_ok()
                    && port
                        .get(1..)
                        .is_none_or(|p| p.is_empty() || p.parse::<u16>().is_ok());
            }
            _ => return false,
        }
    } else {
        match host.rsplit_once(':') {
            Some((name, port)) if port.parse::<u16>().is_ok() => name,
            Some(_) => return false,
            None => host,
        }
    };
    let name = name.strip_suffix('.').unwrap_or(name);
    name.eq_ignore_ascii_case("localhost") || name.parse::<std::net::Ipv4Addr>().is_ok()
}

/// Refuses (403) a request whose `Host` is not [`host_allowed`]; a request without one (not a
/// browser's: HTTP/1.1 browsers always send it) passes.
async fn check_host(req: axum::extract::Request, next: axum::middleware::Next) -> Response {
    if let Some(h) = req.headers().get(header::HOST) {
        let ok = h.to_str().is_ok_and(host_allowed);
        if !ok {
            return (
                StatusCode::FORBIDDEN,
                "the studio answers only requests for localhost or an IP address (Host header)",
            )
                .into_response();
        }
    }
    next.run(req).await
}

async fn index() -> Html<String> {
    Html(page::page())
}

async fn asset(axum::extract::Path(name): axum::extract::Path<String>) -> Response {
    match page::asset(&name) {
        Some((mime, body)) => ([(header::CONTENT_TYPE, mime)], body).into_response(),
        None => (StatusCode::NOT_FOUND, "not found").into_response(),
    }
}

fn current(state: &AppState) -> Result<(Loaded, ParameterSpace), ApiError> {
    let l = state.loaded();
    match &l.space {
        Ok(s) => {
            let s = s.clone();
            Ok((l, s))
        }
        Err(e) => Err(ApiError::file_invalid(e.clone())),
    }
}

async fn model(State(state): State<Arc<AppState>>) -> Result<Json<ModelView>, ApiError> {
    let (l, space) = current(&state)?;
    Ok(Json(studio::model_view(
        &state.shown.display().to_string(),
        &space,
        l.version,
    )))
}

async fn status(State(state): State<Arc<AppState>>) -> Json<Status> {
    let l = state.loaded();
    Json(Status {
        version: l.version,
        error: l.space.err(),
    })
}

/// Reads a JSON body, turning a malformed one into a 400 with serde's message. The body must
/// be declared `application/json` (else 415): a page of another origin cannot send that
/// without a CORS preflight, which this server does not grant, so no other site can make a
/// visitor's browser evaluate or save here.
fn parse_body<T: serde::de::DeserializeOwned>(
    headers: &axum::http::HeaderMap,
    body: &[u8],
) -> Result<T, ApiError> {
    let json = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.trim_start().starts_with("application/json"));
    if !json {
        return Err(ApiError {
            status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
            message: "the request body must be JSON (content-type: application/json)".into(),
            file_error: None,
        });
    }
    serde_json::from_slice(body).map_err(|e| ApiError::bad_request(format!("request body: {e}")))
}

async fn evaluate(
    State(state): State<Arc<AppState>>,
    headers: axum::http::HeaderMap,
    body: axum::body::Bytes,
) -> Result<Json<Evaluation>, ApiError> {
    let req: EvalRequest = parse_body(&headers, &body)?;
    let (l, space) = current(&state)?;
    let st = state.clone();
    tokio::task::spawn_blocking(move || {
        studio::evaluate(&st.shown, &l.source, &space, l.version, &req)
    })
    .await
    .map_err(|e| ApiError::internal(format!("the evaluation stopped: {e}")))?
    .map(Json)
}

/// The save-as target: a plain `.toml` name in the model's directory, canonicalised (a
/// symlink leading out of the directory is refused).
pub fn save_target(state: &AppState, name: &str, overwrite: bool) -> Result<PathBuf, ApiError> {
    let plain = !name.is_empty()
        && name.len() <= 255
        && !name.contains(['/', '\\', '\0'])
        && name != "."
        && name != ".."
        && !name.starts_with('.');
    if !plain {
        return Err(ApiError::forbidden(format!(
            "save as `{name}`: give a plain file name (no directories); files are written only beside the model, in {}",
            state.dir.display()
        )));
    }
    if !name.ends_with(".toml") {
        return Err(ApiError::bad_request(format!(
            "save as `{name}`: the name must end in .toml"
        )));
    }
    let target = state.dir.join(name);
    if std::fs::symlink_metadata(&target).is_ok() {
        let real = target
            .canonicalize()
            .map_err(|e| ApiError::forbidden(format!("save as `{name}`: {e}")))?;
        if real.parent() != Some(state.dir.as_path()) {
            return Err(ApiError::forbidden(format!(
                "save as `{name}`: it leads outside the model's directory ({})",
                real.display()
            )));
        }
        if !real.is_file() {
            return Err(ApiError::forbidden(format!(
                "save as `{name}`: not a regular file"
            )));
        }
        if real == state.path && !overwrite {
            return Err(ApiError::forbidden(format!(
                "save as `{name}`: that is the model file itself; choose a new name (or ask to overwrite it)"
            )));
        }
        if !overwrite {
            return Err(ApiError::forbidden(format!(
                "save as `{name}`: the file exists; choose a new name (or ask to overwrite it)"
            )));
        }
        return Ok(real);
    }
    Ok(target)
}

async fn save(
    State(state): State<Arc<AppState>>,
    headers: axum::http::HeaderMap,
    body: axum::body::Bytes,
) -> Result<Json<Saved>, ApiError> {
    let req: SaveRequest = parse_body(&headers, &body)?;
    let (l, space) = current(&state)?;
    let target = save_target(&state, &req.name, req.overwrite)?;
    let changes = studio::changes(&space, &req.values)?;
    // The values must make a valid model, as the file's validation says.
    space
        .model_with(&changes)
        .map_err(|e| ApiError::invalid(FileError::from_library(&state.shown, &l.source, &e)))?;
    let params = space.parameters();
    let values: Vec<(String, f64)> = changes
        .iter()
        .filter(|&&(i, v)| params[i].value != v)
        .map(|&(i, v)| (params[i].path.clone(), v))
        .collect();
    let text =
        edit::set_toml_values(&l.source, &values, "studio").map_err(ApiError::bad_request)?;
    let mut tmp = tempfile::NamedTempFile::new_in(&state.dir)
        .map_err(|e| ApiError::internal(format!("cannot write in {}: {e}", state.dir.display())))?;
    std::io::Write::write_all(&mut tmp, text.as_bytes())
        .map_err(|e| ApiError::internal(format!("cannot write {}: {e}", target.display())))?;
    let persisted = if req.overwrite {
        tmp.persist(&target).map(|_| ())
    } else {
        tmp.persist_noclobber(&target).map(|_| ())
    };
    persisted.map_err(|e| {
        ApiError::internal(format!("cannot write {}: {}", target.display(), e.error))
    })?;
    Ok(Json(Saved {
        path: target.display().to_string(),
        changed: values.len(),
    }))
}

/// Called once with the bound address.
pub type OnBound = Box<dyn FnOnce(SocketAddr) + Send>;

/// Options of [`serve`].
#[derive(Default)]
pub struct ServeOptions {
    /// Called once with the bound address (after binding, before serving): the CLI prints
    /// the URL from it (and opens a browser on `--open`).
    pub on_bound: Option<OnBound>,
}

/// Serves `file` on `addr` until the process is stopped (Ctrl-C ends it cleanly). Port 0
/// binds an ephemeral port; `opts.on_bound` gets the address actually bound.
pub async fn serve(file: &Path, addr: SocketAddr, opts: ServeOptions) -> Result<(), String> {
    let state = Arc::new(AppState::open(file)?);
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
    let bound = listener
        .local_addr()
        .map_err(|e| format!("cannot read the bound address: {e}"))?;
    if let Some(f) = opts.on_bound {
        f(bound);
    }
    let watched = state.clone();
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(POLL);
        loop {
            tick.tick().await;
            let s = watched.clone();
            let _ = tokio::task::spawn_blocking(move || s.refresh()).await;
        }
    });
    axum::serve(listener, app(state))
        .with_graceful_shutdown(async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await
        .map_err(|e| format!("the server stopped: {e}"))
}
