//! The report of a multi-axis nodal isolation system (placeholder until written).

use std::path::Path;

use anyhow::Result;
use aris::config::Model;
use aris::nodal::NodalSystem;

pub fn system_report(
    _file: &Path,
    _model: &Model,
    _sys: &NodalSystem,
    _dir: &Path,
    _step: &dyn Fn(&str),
) -> Result<serde_json::Value> {
    anyhow::bail!("the report of a system file is not written yet")
}
