//! The split (`split.json`: `{"train": [...], "test": [...]}`, BEHAVE's, with an optional
//! `"val"` list as the built-in dataset writes).

use std::collections::HashSet;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{DataError, Result};

/// Which part of the split a sequence belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SplitPart {
    Train,
    Val,
    Test,
    /// Named in neither list.
    None,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Split {
    pub train: HashSet<String>,
    pub val: HashSet<String>,
    pub test: HashSet<String>,
}

#[derive(Deserialize)]
struct SplitFile {
    train: Vec<String>,
    #[serde(default)]
    val: Vec<String>,
    test: Vec<String>,
}

/// The sequence a 30 fps part belongs to: `X_part2` is `X`, and a trailing digit on the action
/// (`Date02_Sub02_monitor_move2`) is dropped. Names without an action are left alone.
pub fn base_sequence_name(name: &str) -> &str {
    if let Some((base, n)) = name.rsplit_once("_part")
        && !n.is_empty()
        && n.chars().all(|c| c.is_ascii_digit())
    {
        return base;
    }
    let tokens = name.split('_').count();
    let trimmed = name.trim_end_matches(|c: char| c.is_ascii_digit());
    if tokens >= 4 && !trimmed.ends_with('_') && trimmed.len() < name.len() {
        trimmed
    } else {
        name
    }
}

impl Split {
    pub fn read(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|e| DataError::dataset(path, e.to_string()))?;
        let file: SplitFile = serde_json::from_str(&text).map_err(|e| {
            DataError::field(
                path,
                "split",
                format!("expected {{\"train\": [names], \"test\": [names]}}: {e}"),
            )
        })?;
        let split = Self {
            train: file.train.into_iter().collect(),
            val: file.val.into_iter().collect(),
            test: file.test.into_iter().collect(),
        };
        for (a, b, names) in [
            (&split.train, &split.test, "train/test"),
            (&split.train, &split.val, "train/val"),
            (&split.val, &split.test, "val/test"),
        ] {
            if let Some(both) = a.intersection(b).next() {
                return Err(DataError::field(
                    path,
                    names,
                    format!("`{both}` is in both lists"),
                ));
            }
        }
        Ok(split)
    }

    /// The part of the split `name` (or its base sequence) belongs to.
    pub fn part(&self, name: &str) -> SplitPart {
        for candidate in [name, base_sequence_name(name)] {
            if self.train.contains(candidate) {
                return SplitPart::Train;
            }
            if self.val.contains(candidate) {
                return SplitPart::Val;
            }
            if self.test.contains(candidate) {
                return SplitPart::Test;
            }
        }
        SplitPart::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_fps_parts_map_to_their_base() {
        for (part, base) in [
            ("Date02_Sub02_monitor_move2", "Date02_Sub02_monitor_move"),
            ("Date02_Sub02_toolbox_part2", "Date02_Sub02_toolbox"),
            ("Date03_Sub04_boxtiny_part2", "Date03_Sub04_boxtiny"),
            ("Date03_Sub04_yogaball_play2", "Date03_Sub04_yogaball_play"),
            ("Date03_Sub05_chairwood_part2", "Date03_Sub05_chairwood"),
            ("Date04_Sub05_monitor_part2", "Date04_Sub05_monitor"),
            ("Date01_Sub01_backpack_back", "Date01_Sub01_backpack_back"),
            ("Date04_Sub05_boxlarge", "Date04_Sub05_boxlarge"),
        ] {
            assert_eq!(base_sequence_name(part), base, "{part}");
        }
    }
}
