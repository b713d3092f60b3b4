//! "Save as": parameter values written into a copy of the model file's text with `toml_edit`,
//! comments and layout kept, each changed line marked `# studio: was OLD`.

/// The model file's text with the values at `values` (parameter paths, SI) set, each
/// commented `# TAG: was OLD` ahead of the line's own comment; everything else (comments,
/// layout) kept (toml_edit). The one implementation: the CLI's `write::set_toml_values`
/// (`fit --write`, `design --out`) calls it.
pub fn set_toml_values(
    source: &str,
    values: &[(String, f64)],
    tag: &str,
) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = source
        .parse()
        .map_err(|e| format!("cannot re-read the model file to write it: {e}"))?;
    for (path, value) in values {
        let parts: Vec<&str> = path.split('.').collect();
        let item = locate(&mut doc, &parts)
            .ok_or_else(|| format!("cannot place `{path}` in the file (written: `table.key`, `table.NAME.key` and stages given as `[[….stage]]` tables)"))?;
        let old = item
            .as_value()
            .ok_or_else(|| format!("`{path}` is not a value"))?;
        let was = {
            let mut bare = old.clone();
            bare.decor_mut().clear();
            bare.to_string().trim().to_string()
        };
        let comment = old
            .decor()
            .suffix()
            .and_then(|s| s.as_str())
            .map(|s| s.trim().trim_start_matches('#').trim().to_string())
            .unwrap_or_default();
        let mut v = toml_edit::Value::from(*value);
        let suffix = if comment.is_empty() {
            format!("  # {tag}: was {was}")
        } else {
            format!("  # {tag}: was {was}; {comment}")
        };
        v.decor_mut().set_prefix(" ");
        v.decor_mut().set_suffix(suffix);
        *item = toml_edit::Item::Value(v);
    }
    Ok(doc.to_string())
}

/// The item at a parameter path: `table.key`, or `table.NAME.key` for an array of tables whose
/// entry has `name = NAME` (or is the N-th, for `tableN`/`table.N`).
fn locate<'d>(
    doc: &'d mut toml_edit::DocumentMut,
    parts: &[&str],
) -> Option<&'d mut toml_edit::Item> {
    match parts {
        [t, k] => {
            let item = doc.get_mut(t)?;
            if item.is_array_of_tables() {
                // A rig file may write its one isolator as `[[isolator]]`.
                let a = item.as_array_of_tables_mut()?;
                if a.len() != 1 {
                    return None;
                }
                return a.get_mut(0)?.get_mut(k);
            }
            item.as_table_like_mut()?.get_mut(k)
        }
        [t, name, k] => {
            let arr = doc.get_mut(t)?.as_array_of_tables_mut()?;
            let idx = match arr
                .iter()
                .position(|e| e.get("name").and_then(|n| n.as_str()) == Some(name))
            {
                Some(i) => i,
                None => name.parse::<usize>().ok()?.checked_sub(1)?,
            };
            arr.get_mut(idx)?.get_mut(k)
        }
        // A stage of a rig's isolator (`[[isolator.stage]]`): isolator.stage.N.key.
        [t, "stage", n, k] => {
            let item = doc.get_mut(t)?;
            let iso: &mut dyn toml_edit::TableLike = if item.is_array_of_tables() {
                let a = item.as_array_of_tables_mut()?;
                if a.len() != 1 {
                    return None;
                }
                a.get_mut(0)?
            } else {
                item.as_table_like_mut()?
            };
            stage_item(iso, n, k)
        }
        // A stage of a system's named isolator: isolator.NAME.stage.N.key.
        [t, name, "stage", n, k] => {
            let arr = doc.get_mut(t)?.as_array_of_tables_mut()?;
            let idx = arr
                .iter()
                .position(|e| e.get("name").and_then(|v| v.as_str()) == Some(name))?;
            stage_item(arr.get_mut(idx)?, n, k)
        }
        _ => None,
    }
}

/// The key `k` of stage `n` (1-based) of an isolator table written as `[[….stage]]` tables
/// (inline `stages = [{…}]` arrays are not placed: the caller says so).
fn stage_item<'d>(
    iso: &'d mut dyn toml_edit::TableLike,
    n: &str,
    k: &str,
) -> Option<&'d mut toml_edit::Item> {
    let idx = n.parse::<usize>().ok()?.checked_sub(1)?;
    let key = if iso.contains_key("stage") {
        "stage"
    } else {
        "stages"
    };
    iso.get_mut(key)?
        .as_array_of_tables_mut()?
        .get_mut(idx)?
        .get_mut(k)
}
