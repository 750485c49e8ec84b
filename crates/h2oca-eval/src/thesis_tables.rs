//! The thesis's Tables 4.1, 4.2, 4.3 and A.2 rebuilt from an evaluation's per-video scores,
//! the published numbers ([`crate::published`]) in a column beside ours. Ours are means over
//! videos with their 95 % bootstrap interval (recordings resampled), `mean [low, high]`; a
//! cell is `-` where a side has no such row (a method the thesis did not run, or one we do
//! not reimplement), and `not in this dataset` where the videos are missing.

use crate::evaluation::{Means, VideoScore};
use crate::published::{self, TABLE_A2_MEAN, TABLE_A2_METHODS};
use crate::score::Scores;

/// The method names the evaluation gave the runs the tables need.
#[derive(Debug, Clone, Copy)]
pub struct Methods<'a> {
    /// H2O-CA trained with the next-frame loss, with the next-4 loss (the thesis's model for
    /// Tables 4.2, 4.3 and A.2), chained, and the encoder-only network: Table 4.1's setups.
    pub next_frame: &'a str,
    pub next_4: &'a str,
    pub chain: &'a str,
    pub encoder: &'a str,
    pub nearest: &'a str,
    pub hold: &'a str,
}

/// One table: its file stem, title, what it shows, header and cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub stem: &'static str,
    pub title: String,
    pub note: String,
    pub head: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// Which of our rows a cell reads: a method, a mode (`next-1`, `recursive`), a human input.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pick<'a> {
    method: &'a str,
    mode: &'a str,
    input: &'a str,
}

/// One of our metrics, read from a mean.
type Metric = fn(&Scores) -> f64;
/// One of the thesis's, read from a published row.
type PublishedMetric<R> = fn(&R) -> Option<f64>;

const CLEAN: &str = "clean";
const REGRESSOR: &str = "regressor";
const RECURSIVE: &str = "recursive";
const NOT_HERE: &str = "not in this dataset";

/// The means of the rows `pick` selects among those `keep` lets through; `None` when there
/// are none.
fn means(rows: &[VideoScore], pick: Pick<'_>, keep: impl Fn(&VideoScore) -> bool) -> Option<Means> {
    let chosen: Vec<&VideoScore> = rows
        .iter()
        .filter(|r| r.method == pick.method && r.mode == pick.mode && r.input == pick.input)
        .filter(|r| keep(r))
        .collect();
    if chosen.is_empty() {
        return None;
    }
    let scores: Vec<Scores> = chosen.iter().map(|r| r.scores.clone()).collect();
    let recordings: Vec<&str> = chosen.iter().map(|r| r.recording()).collect();
    Some(Means::of(&scores, &recordings))
}

/// A number to `digits` decimals, `-` when not finite.
fn number(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

/// A published value to `digits` decimals, or all of its own where it has more (the thesis's
/// numbers are never rounded); `-` for none.
fn published(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| {
        let short = number(v, digits);
        if short.parse::<f64>() == Ok(v) {
            short
        } else {
            format!("{v}")
        }
    })
}

/// Our mean of `metric` with its interval, or `missing` when there is no row.
fn ours(m: Option<&Means>, metric: Metric, digits: usize, missing: &str) -> String {
    let Some(m) = m else { return missing.into() };
    let (mean, low, high) = (metric(&m.mean), metric(&m.ci95.0), metric(&m.ci95.1));
    if low.is_finite() && high.is_finite() {
        format!(
            "{} [{}, {}]",
            number(mean, digits),
            number(low, digits),
            number(high, digits)
        )
    } else {
        number(mean, digits)
    }
}

/// A row's label for a pick: the setup, mode and input in words.
fn describe(label: &str, pick: Pick<'_>) -> String {
    let mode = match pick.mode.strip_prefix("next-") {
        Some(n) => format!("n = {n}"),
        None => pick.mode.to_string(),
    };
    format!("{label}, {mode}, {} input", pick.input)
}

/// Every table, from `rows` (one per video, method, mode and input). Table 4.1 reads the
/// videos of `camera` alone when given (the thesis's camera 3) and some are there.
pub fn tables(rows: &[VideoScore], methods: &Methods<'_>, camera: Option<usize>) -> Vec<Table> {
    let scoped = Scope::new(rows, camera);
    vec![
        table_4_1(&scoped, methods),
        table_4_2(&scoped, methods),
        table_4_3(&scoped, methods),
        table_a2(rows, &scoped, methods),
    ]
}

/// The rows Tables 4.1 to 4.3 (and A.2's last mean) read: those of one camera when some are
/// of it, else all; and those in words.
struct Scope {
    rows: Vec<VideoScore>,
    words: String,
}

impl Scope {
    fn new(rows: &[VideoScore], camera: Option<usize>) -> Self {
        let suffix = camera.map(|c| format!(".{c}"));
        let on_camera = |r: &VideoScore| suffix.as_ref().is_none_or(|s| r.video.ends_with(s));
        let any = rows.iter().any(on_camera);
        let words = match (camera, any) {
            (Some(c), true) => format!("camera {c} of the test split"),
            (Some(_), false) => {
                "the test split (none of its videos is the thesis's camera's)".into()
            }
            (None, _) => "the test split".into(),
        };
        Self {
            rows: rows
                .iter()
                .filter(|r| !any || on_camera(r))
                .cloned()
                .collect(),
            words,
        }
    }
}

fn table_4_1(scope: &Scope, m: &Methods<'_>) -> Table {
    let rows = &scope.rows;
    let setups = [
        ("H2O-CA w/ next-frame loss", m.next_frame),
        ("H2O-CA", m.next_4),
        ("H2O-CA chain", m.chain),
        ("H2O-Encoder", m.encoder),
    ];
    let mut cells = Vec::new();
    for (label, method) in setups {
        let mut modes: Vec<String> = published::TABLE_4_1
            .iter()
            .filter(|r| r.setup == label)
            .map(|r| format!("next-{}", r.next_n))
            .collect();
        modes.push(RECURSIVE.into());
        for mode in &modes {
            let thesis = published::TABLE_4_1
                .iter()
                .find(|r| r.setup == label && format!("next-{}", r.next_n) == *mode);
            let pick = Pick {
                method,
                mode,
                input: CLEAN,
            };
            let our = means(rows, pick, |_| true);
            cells.push(vec![
                label.to_string(),
                mode.trim_start_matches("next-").to_string(),
                published(thesis.map(|r| r.add), 2),
                ours(our.as_ref(), |s| s.add_auc, 2, NOT_HERE),
                published(thesis.map(|r| r.cd_cm), 2),
                ours(our.as_ref(), |s| s.cd_cm, 2, NOT_HERE),
            ]);
        }
    }
    let scope = &scope.words;
    Table {
        stem: "table_4_1",
        title: "Table 4.1: ablation".into(),
        note: format!(
            "Each setup trained with the thesis's recipe and scored on {scope} with clean human \
             input. n = 1 and n = 4 reset the object to the ground truth every n frames, \
             recursive never does (a row the thesis does not have). ADD is the AUC of ADD over \
             0-10 cm (the original code's range); CD is thesis eq. 4.2, both directions summed."
        ),
        head: [
            "setup",
            "next-n",
            "ADD % (published)",
            "ADD % (ours)",
            "CD cm (published)",
            "CD cm (ours)",
        ]
        .map(String::from)
        .to_vec(),
        rows: cells,
    }
}

/// The rows of our methods that Tables 4.2 and 4.3 add below the thesis's own: H2O-CA
/// recursive with each input, and the baselines recursive from the regressor's human.
fn our_rows<'a>(m: &Methods<'a>) -> Vec<(&'static str, Pick<'a>)> {
    let pick = |method, input| Pick {
        method,
        mode: RECURSIVE,
        input,
    };
    vec![
        ("H2O-CA", pick(m.next_4, CLEAN)),
        ("H2O-CA", pick(m.next_4, REGRESSOR)),
        ("nearest neighbour (ours)", pick(m.nearest, REGRESSOR)),
        ("hold", pick(m.hold, REGRESSOR)),
    ]
}

fn table_4_2(scope: &Scope, m: &Methods<'_>) -> Table {
    let rows = &scope.rows;
    let [nn, popup, h2oca] = published::TABLE_4_2;
    let thesis_rows = [
        (
            "NN baseline [22] / nearest neighbour (ours)",
            Some(nn),
            Some(Pick {
                method: m.nearest,
                mode: RECURSIVE,
                input: CLEAN,
            }),
        ),
        ("Object pop-up [22]", Some(popup), None),
        (
            "H2O-CA, n = 1, clean input",
            Some(h2oca),
            Some(Pick {
                method: m.next_4,
                mode: "next-1",
                input: CLEAN,
            }),
        ),
    ];
    let mut cells = Vec::new();
    let mut push = |label: String, thesis: Option<published::CentreRow>, pick: Option<Pick<'_>>| {
        let our = pick.and_then(|p| means(rows, p, |_| true));
        let missing = if pick.is_some() { NOT_HERE } else { "-" };
        cells.push(vec![
            label,
            published(thesis.and_then(|r| r.ec_m), 4),
            ours(our.as_ref(), |s| s.ec_m, 4, missing),
            published(thesis.and_then(|r| r.v2v_m), 4),
            ours(our.as_ref(), |s| s.v2v_m, 4, missing),
        ]);
    };
    for (label, thesis, pick) in thesis_rows {
        push(label.to_string(), thesis, pick);
    }
    for (label, pick) in our_rows(m) {
        push(describe(label, pick), None, Some(pick));
    }
    Table {
        stem: "table_4_2",
        title: "Table 4.2: centre and vertex errors on BEHAVE".into(),
        note: format!(
            "E_c is the distance between the predicted and the true centroid (thesis eq. 4.4), \
             E_v2v the root mean square vertex distance, both in metres, on {}. The thesis's \
             NN row is Object pop-up's nearest-neighbour baseline (a training frame found from \
             the human alone); ours searches the training windows by the human's and the \
             object's motion, and is scored recursive (no ground truth after the start). \
             Object pop-up is not reimplemented.",
            scope.words
        ),
        head: [
            "method",
            "E_c m (published)",
            "E_c m (ours)",
            "E_v2v m (published)",
            "E_v2v m (ours)",
        ]
        .map(String::from)
        .to_vec(),
        rows: cells,
    }
}

fn table_4_3(scope: &Scope, m: &Methods<'_>) -> Table {
    let rows = &scope.rows;
    let [chore, vahoit, h2oca] = published::TABLE_4_3;
    let mut cells = Vec::new();
    let mut push = |label: String, thesis: Option<published::JointRow>, pick: Option<Pick<'_>>| {
        let our = pick.and_then(|p| means(rows, p, |_| true));
        let missing = if pick.is_some() { NOT_HERE } else { "-" };
        let metrics: [(PublishedMetric<published::JointRow>, Metric); 4] = [
            (|r| r.w1_human_cm, |s| s.joint_w1_human_cm),
            (|r| r.w1_object_cm, |s| s.joint_w1_object_cm),
            (|r| r.w10s_human_cm, |s| s.joint_w10s_human_cm),
            (|r| r.w10s_object_cm, |s| s.joint_w10s_object_cm),
        ];
        let mut row = vec![label];
        for (theirs, mine) in metrics {
            row.push(published(thesis.as_ref().and_then(theirs), 2));
            row.push(ours(our.as_ref(), mine, 2, missing));
        }
        cells.push(row);
    };
    push("CHORE [38]".into(), Some(chore), None);
    push("VAHOIT [39]".into(), Some(vahoit), None);
    let thesis_pick = Pick {
        method: m.next_4,
        mode: "next-1",
        input: CLEAN,
    };
    push(
        describe("H2O-CA", thesis_pick),
        Some(h2oca),
        Some(thesis_pick),
    );
    for (label, pick) in our_rows(m) {
        push(describe(label, pick), None, Some(pick));
    }
    let mut head = vec!["method".to_string()];
    for column in ["w=1 SMPL", "w=1 object", "w=10 s SMPL", "w=10 s object"] {
        head.push(format!("{column} cm (published)"));
        head.push(format!("{column} cm (ours)"));
    }
    Table {
        stem: "table_4_3",
        title: "Table 4.3: human and object errors after joint Procrustes alignment".into(),
        note: format!(
            "The human's and the object's vertices aligned to the truth by one similarity \
               fitted on both, per frame (w = 1) and per 10 s window, then each one's Chamfer \
               distance (thesis eq. 4.2) in cm, on every 10th frame of {}. The human is the one \
               the tracker was given: the truth for clean input (its error is what the \
               alignment moves it by), an avatar regressor's for regressor input, as CHORE and \
               VAHOIT reconstruct it from RGB. The thesis's 0.02 cm aligned the object alone, \
               which removes every error of a rigid template.",
            scope.words
        ),
        head,
        rows: cells,
    }
}

fn table_a2(rows: &[VideoScore], scope: &Scope, m: &Methods<'_>) -> Table {
    let picks = [
        Pick {
            method: m.next_4,
            mode: "next-1",
            input: CLEAN,
        },
        Pick {
            method: m.next_4,
            mode: RECURSIVE,
            input: CLEAN,
        },
    ];
    let metrics: [Metric; 3] = [|s| s.adds_auc_50cm, |s| s.add_auc_50cm, |s| s.cd_cm];
    let listed = published::table_a2();
    let videos: Vec<&str> = listed.iter().map(|r| r.video.as_str()).collect();
    let mut cells = Vec::new();
    let mut push = |video: &str,
                    thesis: &published::VideoRow,
                    rows: &[VideoScore],
                    keep: &dyn Fn(&VideoScore) -> bool| {
        let ours_here: Vec<Option<Means>> = picks.iter().map(|&p| means(rows, p, keep)).collect();
        for (k, metric) in published::TABLE_A2_METRICS.iter().enumerate() {
            let mut row = vec![video.to_string(), metric.to_string()];
            row.extend(thesis.values[k].iter().map(|v| published(*v, 2)));
            row.extend(
                ours_here
                    .iter()
                    .map(|o| ours(o.as_ref(), metrics[k], 2, NOT_HERE)),
            );
            cells.push(row);
        }
    };
    for thesis in listed.iter().filter(|r| r.video != TABLE_A2_MEAN) {
        if rows.iter().any(|r| r.video == thesis.video) {
            push(&thesis.video, thesis, rows, &|r| r.video == thesis.video);
        }
    }
    let mean = listed.last().expect("Table A.2 ends with its means");
    push("Mean (the thesis's videos here)", mean, rows, &|r| {
        videos.contains(&r.video.as_str())
    });
    let everything = format!("Mean ({})", scope.words);
    push(&everything, mean, &scope.rows, &|_| true);
    let mut head = vec!["video".to_string(), "metric".to_string()];
    head.extend(TABLE_A2_METHODS.iter().map(|n| format!("{n} (published)")));
    head.push("H2O-CA n = 1 (ours)".into());
    head.push("H2O-CA recursive (ours)".into());
    let present = cells.len() / 3 - 2;
    Table {
        stem: "table_a2",
        title: "Table A.2: per video".into(),
        note: format!(
            "The thesis's videos found in this dataset's evaluation ({present} of {}), each with \
             the published numbers and ours (H2O-CA trained with the next-4 loss, clean human \
             input), then the means: the published ones are over the thesis's videos, ours \
             over those of them here and over {}. ADD-S and ADD are AUCs over 0-50 cm in %, \
             CD in cm (thesis eq. 4.2).",
            listed.len() - 1,
            scope.words
        ),
        head,
        rows: cells,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(video: &str, method: &str, mode: &str, input: &str, add: f64) -> VideoScore {
        VideoScore {
            video: video.into(),
            method: method.into(),
            mode: mode.into(),
            input: input.into(),
            scores: Scores {
                frames: 10,
                add_auc: add,
                add_auc_50cm: add,
                ec_m: add / 1000.0,
                ..Scores::default()
            },
            add_by_frame: Vec::new(),
        }
    }

    const METHODS: Methods<'static> = Methods {
        next_frame: "nf",
        next_4: "n4",
        chain: "ch",
        encoder: "enc",
        nearest: "nn",
        hold: "hold",
    };

    #[test]
    fn ours_sit_beside_the_published_numbers_and_missing_rows_say_so() {
        let rows = vec![
            row("Date03_Sub03_boxlarge.2", "n4", "next-1", "clean", 40.0),
            row("Date03_Sub03_boxlarge.3", "n4", "next-1", "clean", 60.0),
            row("Date03_Sub03_boxlarge.2", "n4", "recursive", "clean", 20.0),
            row("Date09_Sub09_other.3", "n4", "next-1", "clean", 80.0),
        ];
        let tables = tables(&rows, &METHODS, Some(3));
        let stems: Vec<&str> = tables.iter().map(|t| t.stem).collect();
        assert_eq!(stems, ["table_4_1", "table_4_2", "table_4_3", "table_a2"]);
        for t in &tables {
            assert!(t.rows.iter().all(|r| r.len() == t.head.len()), "{}", t.stem);
        }
        // Table 4.1, H2O-CA at n = 1: the published 75.78 beside our camera-3 mean (two videos
        // of two recordings: an interval).
        let t41 = &tables[0];
        let h2oca_1 = t41
            .rows
            .iter()
            .find(|r| r[0] == "H2O-CA" && r[1] == "1")
            .unwrap();
        assert_eq!(h2oca_1[2], "75.78");
        assert!(h2oca_1[3].starts_with("70.00 ["), "{h2oca_1:?}");
        // A setup not evaluated, and our recursive row the thesis does not have.
        let chain = t41.rows.iter().find(|r| r[0] == "H2O-CA chain").unwrap();
        assert_eq!((chain[2].as_str(), chain[3].as_str()), ("69.89", NOT_HERE));
        let recursive = t41
            .rows
            .iter()
            .find(|r| r[0] == "H2O-CA" && r[1] == "recursive")
            .unwrap();
        assert_eq!(recursive[2], "-");
        // Table 4.2: Object pop-up is published only; H2O-CA at n = 1 is the mean of all three.
        let t42 = &tables[1];
        assert_eq!(t42.rows[1][0], "Object pop-up [22]");
        assert_eq!(
            (t42.rows[1][1].as_str(), t42.rows[1][2].as_str()),
            ("0.0663", "-")
        );
        // Tables 4.2 and 4.3 read camera 3 alone, as Table 4.1.
        assert!(t42.rows[2][2].starts_with("0.0700 ["), "{:?}", t42.rows[2]);
        // Table A.2: the one listed video present, with the thesis's numbers and ours, then
        // the two means (the listed video alone, and all its test videos).
        let a2 = &tables[3];
        assert_eq!(a2.rows.len(), 3 * 3);
        let add = &a2.rows[1];
        assert_eq!(
            (add[0].as_str(), add[1].as_str()),
            ("Date03_Sub03_boxlarge.2", "ADD")
        );
        assert_eq!(
            (add[8].as_str(), add[9].as_str(), add[10].as_str()),
            ("69.50", "40.00", "20.00")
        );
        assert_eq!(a2.rows[4][9], "40.00");
        assert_eq!(a2.rows[7][0], "Mean (camera 3 of the test split)");
        assert!(a2.rows[7][9].starts_with("70.00"), "{:?}", a2.rows[7]);
        assert_eq!(a2.rows[7][8], "77.34");
    }
}
