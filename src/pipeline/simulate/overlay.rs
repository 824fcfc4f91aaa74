//! A calibration overlay: values that replace keys of the model files (`calibrated.toml`, written by
//! `topo calibrate`, applied by `topo simulate --calibration FILE` and `topo diagnose`).
//!
//! Its top-level tables are the model files by stem (`engine`, `ringpack`, `lubricant`, `loadmap`,
//! `simulate`); below them the file's own keys. An array of tables is addressed by element: `[[ring]]` by its
//! `name` (`[ringpack.ring.top]`), `[[point]]` by its 1-based position (`[loadmap.point.3]`). A key the overlay
//! sets replaces the file's (tables merge key by key); the file's other keys stay.
use crate::units::ConfigError;
use std::path::{Path, PathBuf};

/// Values that replace keys of the model files.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overlay {
    /// Where it was read from (for messages), if from a file.
    pub source: Option<PathBuf>,
    /// `file stem → table`.
    pub table: toml::Table,
}

/// The model files an overlay may address, by stem.
const STEMS: [&str; 5] = ["engine", "ringpack", "lubricant", "loadmap", "simulate"];

impl Overlay {
    /// Read an overlay file.
    ///
    /// # Errors
    /// [`ConfigError::File`] when it cannot be read or parsed, or names a file that is not a model file.
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let table = crate::units::read_toml(path)?;
        let o = Overlay {
            source: Some(path.to_path_buf()),
            table,
        };
        o.check()?;
        Ok(o)
    }

    fn origin(&self) -> PathBuf {
        self.source.clone().unwrap_or_else(|| PathBuf::from("calibration overlay"))
    }

    fn check(&self) -> Result<(), ConfigError> {
        for (k, v) in &self.table {
            if !STEMS.contains(&k.as_str()) || !v.is_table() {
                return Err(ConfigError::File {
                    path: self.origin(),
                    detail: format!(
                        "[{k}]: an overlay's top-level tables are model files by stem ({}), each a table",
                        STEMS.join(", ")
                    ),
                });
            }
        }
        Ok(())
    }

    /// Set `value` at `path` (file stem first, e.g. `["ringpack", "ring", "top", "psi_end_gap"]`).
    pub fn set(&mut self, path: &[&str], value: toml::Value) {
        let (last, parents) = path.split_last().expect("a key path has at least one element");
        let mut t = &mut self.table;
        for p in parents {
            t = t
                .entry((*p).to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .expect("overlay paths are tables down to their key");
        }
        t.insert((*last).to_string(), value);
    }

    /// The overlay as TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(&self.table).unwrap_or_default()
    }

    /// Apply the overlay's part for the file `stem` to its parsed `table` (read from `path`).
    ///
    /// # Errors
    /// [`ConfigError::File`] naming the overlay and the key when it addresses a ring or point the file does
    /// not have, or replaces a table with a value (or the reverse).
    pub fn apply(&self, stem: &str, path: &Path, table: &mut toml::Table) -> Result<(), ConfigError> {
        match self.table.get(stem).and_then(|v| v.as_table()) {
            Some(over) => merge(table, over, stem, path, &self.origin()),
            None => Ok(()),
        }
    }
}

fn merge(base: &mut toml::Table, over: &toml::Table, at: &str, file: &Path, origin: &Path) -> Result<(), ConfigError> {
    let err = |key: &str, detail: String| ConfigError::File {
        path: origin.to_path_buf(),
        detail: format!("{at}.{key}: {detail} (in {})", file.display()),
    };
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Array(items)), toml::Value::Table(by_element)) => {
                for (sel, part) in by_element {
                    let part = part
                        .as_table()
                        .ok_or_else(|| err(&format!("{k}.{sel}"), "an array element is set by a table".into()))?;
                    let pos = select(items, sel).ok_or_else(|| {
                        err(
                            &format!("{k}.{sel}"),
                            format!(
                                "no [[{k}]] named {sel:?} (or at 1-based position {sel}); the file has {}",
                                items.len()
                            ),
                        )
                    })?;
                    let t = items[pos]
                        .as_table_mut()
                        .ok_or_else(|| err(k, "not an array of tables".into()))?;
                    merge(t, part, &format!("{at}.{k}.{sel}"), file, origin)?;
                }
            }
            (Some(toml::Value::Table(t)), toml::Value::Table(part)) => {
                merge(t, part, &format!("{at}.{k}"), file, origin)?;
            }
            (Some(toml::Value::Table(_)), _) => {
                return Err(err(k, "the file has a table here; set its keys instead".into()));
            }
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
    Ok(())
}

/// The element of an array of tables that `sel` names: by its `name` key, else by 1-based position.
fn select(items: &[toml::Value], sel: &str) -> Option<usize> {
    items
        .iter()
        .position(|it| it.get("name").and_then(|n| n.as_str()) == Some(sel))
        .or_else(|| sel.parse::<usize>().ok().filter(|&i| i >= 1 && i <= items.len()).map(|i| i - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlay_merges_by_ring_name_and_point_position() {
        let mut base: toml::Table = r#"
            [[ring]]
            name = "top"
            end_gap = "0.5 mm"
            [[ring]]
            name = "second"
            end_gap = "0.6 mm"
            [gas]
            a = 1
            b = 2
        "#
        .parse()
        .unwrap();
        let mut o = Overlay::default();
        o.set(&["ringpack", "ring", "second", "psi_end_gap"], toml::Value::Float(0.7));
        o.set(&["ringpack", "gas", "b"], toml::Value::Integer(5));
        o.apply("ringpack", Path::new("ringpack.toml"), &mut base).unwrap();
        let rings = base["ring"].as_array().unwrap();
        assert_eq!(rings[1]["psi_end_gap"].as_float(), Some(0.7));
        assert!(rings[0].get("psi_end_gap").is_none());
        assert_eq!(rings[1]["end_gap"].as_str(), Some("0.6 mm"));
        assert_eq!(base["gas"]["a"].as_integer(), Some(1));
        assert_eq!(base["gas"]["b"].as_integer(), Some(5));
        // by position, and a ring that is not there
        let mut o = Overlay::default();
        o.set(&["ringpack", "ring", "1", "end_gap"], toml::Value::String("0.4 mm".into()));
        o.apply("ringpack", Path::new("ringpack.toml"), &mut base).unwrap();
        assert_eq!(base["ring"][0]["end_gap"].as_str(), Some("0.4 mm"));
        let mut o = Overlay::default();
        o.set(&["ringpack", "ring", "oil", "end_gap"], toml::Value::String("0.4 mm".into()));
        let e = o.apply("ringpack", Path::new("ringpack.toml"), &mut base).unwrap_err().to_string();
        assert!(e.contains("ring.oil") && e.contains("no [[ring]] named"), "{e}");
    }
}
