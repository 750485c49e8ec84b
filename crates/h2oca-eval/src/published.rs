//! The thesis's published numbers, transcribed from it: Tables 4.1, 4.2 (its BEHAVE columns),
//! 4.3 and A.2, for the tables that put ours beside them (`h2oca reproduce`). `None` where the
//! thesis gives no value.

/// A row of Table 4.1: a setup trained as the thesis did, scored resetting every `next_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AblationRow {
    pub setup: &'static str,
    pub next_n: usize,
    /// ADD AUC, %.
    pub add: f64,
    /// Chamfer distance, cm.
    pub cd_cm: f64,
}

/// Table 4.1 (camera 3 of BEHAVE's test split, ground-truth templates).
pub const TABLE_4_1: [AblationRow; 6] = [
    AblationRow {
        setup: "H2O-CA w/ next-frame loss",
        next_n: 1,
        add: 81.29,
        cd_cm: 0.95,
    },
    AblationRow {
        setup: "H2O-CA w/ next-frame loss",
        next_n: 4,
        add: 53.80,
        cd_cm: 2.20,
    },
    AblationRow {
        setup: "H2O-CA",
        next_n: 1,
        add: 75.78,
        cd_cm: 1.67,
    },
    AblationRow {
        setup: "H2O-CA",
        next_n: 4,
        add: 59.09,
        cd_cm: 2.00,
    },
    AblationRow {
        setup: "H2O-CA chain",
        next_n: 4,
        add: 69.89,
        cd_cm: 1.38,
    },
    AblationRow {
        setup: "H2O-Encoder",
        next_n: 1,
        add: 73.99,
        cd_cm: 1.13,
    },
];

/// A row of Table 4.2's BEHAVE columns: centre error and vertex error, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentreRow {
    pub method: &'static str,
    pub ec_m: Option<f64>,
    pub v2v_m: Option<f64>,
}

/// Table 4.2, BEHAVE (the nearest-neighbour baseline and Object pop-up as Petrov et al.
/// report them; H2O-CA at n = 1).
pub const TABLE_4_2: [CentreRow; 3] = [
    CentreRow {
        method: "NN Baseline [22]",
        ec_m: Some(0.0802),
        v2v_m: Some(0.3445),
    },
    CentreRow {
        method: "Object pop-up [22]",
        ec_m: Some(0.0663),
        v2v_m: Some(0.2900),
    },
    CentreRow {
        method: "H2O-CA",
        ec_m: Some(0.01965),
        v2v_m: None,
    },
];

/// A row of Table 4.3: the human's and the object's errors (cm) after one joint similarity
/// per frame (`w = 1`) and per 10 s window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRow {
    pub method: &'static str,
    pub w1_human_cm: Option<f64>,
    pub w1_object_cm: Option<f64>,
    pub w10s_human_cm: Option<f64>,
    pub w10s_object_cm: Option<f64>,
}

/// Table 4.3 (CHORE and VisTracker reconstruct from RGB; H2O-CA at n = 1).
pub const TABLE_4_3: [JointRow; 3] = [
    JointRow {
        method: "CHORE [38]",
        w1_human_cm: Some(5.55),
        w1_object_cm: Some(10.02),
        w10s_human_cm: Some(18.33),
        w10s_object_cm: Some(20.32),
    },
    JointRow {
        method: "VAHOIT [39]",
        w1_human_cm: Some(5.25),
        w1_object_cm: Some(8.04),
        w10s_human_cm: Some(7.81),
        w10s_object_cm: Some(8.49),
    },
    JointRow {
        method: "H2O-CA",
        w1_human_cm: None,
        w1_object_cm: Some(0.02),
        w10s_human_cm: None,
        w10s_object_cm: None,
    },
];

/// Table A.2's methods, in its column order (the thesis's "Bundle" is BundleSDF).
pub const TABLE_A2_METHODS: [&str; 7] = [
    "DROID-SLAM",
    "BundleTrack",
    "KinectFusion",
    "NICE-SLAM",
    "SDF-2-SDF",
    "BundleSDF",
    "H2O-CA",
];

/// Table A.2's metrics, in its row order: ADD-S and ADD AUCs over 0-50 cm (%), Chamfer (cm).
pub const TABLE_A2_METRICS: [&str; 3] = ["ADD-S", "ADD", "CD"];

/// The row of Table A.2 that holds its means.
pub const TABLE_A2_MEAN: &str = "Mean";

/// One video of Table A.2 (or its means): each metric's value per method.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoRow {
    pub video: String,
    /// Indexed as [`TABLE_A2_METRICS`], then [`TABLE_A2_METHODS`].
    pub values: [[Option<f64>; 7]; 3],
}

const TABLE_A2: &str = include_str!("../data/thesis-table-a2.tsv");

/// Table A.2's rows: the videos in the thesis's order, then its means ([`TABLE_A2_MEAN`]).
pub fn table_a2() -> Vec<VideoRow> {
    parse_table_a2(TABLE_A2).expect("the transcribed Table A.2 parses")
}

/// Table A.2 from its tab-separated form: `#` comments, a header, then per video one line per
/// metric (`video, metric, value per method`, `-` for none).
fn parse_table_a2(text: &str) -> Result<Vec<VideoRow>, String> {
    let mut rows: Vec<VideoRow> = Vec::new();
    let lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty());
    for (k, line) in lines.enumerate().skip(1) {
        let fields: Vec<&str> = line.split('\t').collect();
        let [video, metric, values @ ..] = fields.as_slice() else {
            return Err(format!("line {k}: too few fields"));
        };
        let m = TABLE_A2_METRICS
            .iter()
            .position(|n| n == metric)
            .ok_or_else(|| format!("line {k}: unknown metric {metric}"))?;
        if values.len() != TABLE_A2_METHODS.len() {
            return Err(format!("line {k}: {} values, not 7", values.len()));
        }
        if rows.last().is_none_or(|r| r.video != *video) {
            rows.push(VideoRow {
                video: video.to_string(),
                values: [[None; 7]; 3],
            });
        }
        let row = rows.last_mut().expect("just pushed");
        for (cell, value) in row.values[m].iter_mut().zip(values) {
            *cell = match *value {
                "-" => None,
                v => Some(v.parse().map_err(|e| format!("line {k}: {v}: {e}"))?),
            };
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thesis beside the BEHAVE sample (`../shared/reference`), when it is there.
    fn thesis() -> Option<String> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../../shared/reference/thesis.txt");
        std::fs::read_to_string(&dir).ok()
    }

    fn cell(v: Option<f64>) -> String {
        v.map_or("-".into(), |v| format!("{v}"))
    }

    #[test]
    fn table_a2_has_its_70_videos_and_its_means() {
        let rows = table_a2();
        assert_eq!(rows.len(), 71);
        assert_eq!(rows[0].video, "Date03_Sub03_boxlarge.2");
        assert_eq!(rows[0].values[1][6], Some(69.50));
        let mean = rows.last().unwrap();
        assert_eq!(mean.video, TABLE_A2_MEAN);
        assert_eq!(
            mean.values[1],
            [32.29, 45.03, 28.45, 11.93, 10.05, 67.52, 77.34].map(Some)
        );
        // H2O-CA has no ADD-S anywhere; every other cell is given.
        assert!(rows.iter().all(|r| r.values[0][6].is_none()));
        assert!(
            rows.iter()
                .all(|r| r.values.iter().flatten().filter(|v| v.is_none()).count() == 1)
        );
        assert!(
            parse_table_a2("h\nv\tADD-X\t1\t2\t3\t4\t5\t6\t7")
                .unwrap_err()
                .contains("ADD-X")
        );
        assert!(
            parse_table_a2("h\nv\tADD\t1\t2")
                .unwrap_err()
                .contains("2 values")
        );
    }

    /// Every transcribed number is the thesis's: its Table A.2 section read afresh, and each
    /// row of Tables 4.1 to 4.3 found as a line of it.
    #[test]
    fn the_transcription_is_the_thesis() {
        let Some(text) = thesis() else {
            assert!(std::env::var_os("CI").is_none(), "the thesis is missing");
            eprintln!("skipped: no ../shared/reference/thesis.txt");
            return;
        };
        let lines: Vec<&str> = text.lines().collect();
        let start = lines
            .iter()
            .position(|l| l.starts_with("Video\tMetric\tDROID-SLAM"))
            .unwrap();
        let mut video = "";
        let mut k = 0;
        let rows = table_a2();
        for line in &lines[start + 1..] {
            if line.starts_with("Table A.2") {
                break;
            }
            if line.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split('\t').collect();
            if !f[0].is_empty() {
                video = f[0];
            }
            let row = &rows[k / 3];
            assert_eq!(row.video, video);
            let ours: Vec<String> = row.values[k % 3].iter().map(|v| cell(*v)).collect();
            let theirs: Vec<f64> = f[2..].iter().filter_map(|v| v.parse().ok()).collect();
            let ours_num: Vec<f64> = row.values[k % 3].iter().flatten().copied().collect();
            assert_eq!(
                ours_num,
                theirs,
                "{video} {}: {ours:?}",
                TABLE_A2_METRICS[k % 3]
            );
            k += 1;
        }
        assert_eq!(k, 3 * rows.len());
        let has = |row: String| {
            assert!(
                text.lines().any(|l| l.trim_end() == row),
                "not in the thesis: {row:?}"
            );
        };
        for (i, r) in TABLE_4_1.iter().enumerate() {
            let label = if i > 0 && TABLE_4_1[i - 1].setup == r.setup {
                ""
            } else {
                r.setup
            };
            has(format!(
                "{label}\t{}\t{:.2}\t{:.2}",
                r.next_n, r.add, r.cd_cm
            ));
        }
        // Table 4.2's line of `method` (its 7 fields), quotes taken off the name: its fields
        // after `skip` as numbers (`None` for "-").
        let numbers = |method: &str, skip: usize| -> Vec<Option<f64>> {
            let line = text
                .lines()
                .map(|l| l.replace(['“', '”'], ""))
                .find(|l| {
                    l.trim_start().starts_with(&format!("{method}\t")) && l.split('\t').count() == 7
                })
                .unwrap_or_else(|| panic!("{method} not in the thesis"));
            let fields: Vec<&str> = line.trim_start().split('\t').collect();
            fields[skip..].iter().map(|v| v.parse().ok()).collect()
        };
        for r in TABLE_4_2 {
            // GRAB's two columns, then BEHAVE's.
            assert_eq!(
                numbers(r.method, 1)[2..4],
                [r.ec_m, r.v2v_m],
                "{}",
                r.method
            );
        }
        for r in TABLE_4_3 {
            let values = [
                r.w1_human_cm,
                r.w1_object_cm,
                r.w10s_human_cm,
                r.w10s_object_cm,
            ]
            .map(cell);
            let tail = format!("{}\t{}", r.method, values.join("\t"));
            assert!(
                text.lines().any(|l| l.trim().ends_with(&tail)),
                "not in the thesis: {tail:?}"
            );
        }
    }
}
