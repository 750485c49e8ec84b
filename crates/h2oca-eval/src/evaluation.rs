//! An evaluation's results: one score per (video, method, mode), written as the per-video table
//! (thesis Table A.2's layout), means per method and mode, and plots.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;
use serde::Serialize;

use crate::EvalError;
use crate::plot::{FONT, png};
use crate::score::{AUC_MAX_M, Scores};
use crate::table::write_records;

/// One trajectory's scores: `video` is `<sequence>.<camera>` as in the thesis's tables.
#[derive(Debug, Clone)]
pub struct VideoScore {
    pub video: String,
    pub method: String,
    pub mode: String,
    /// The human input the tracker saw (`clean`, `regressor`).
    pub input: String,
    pub scores: Scores,
    /// ADD of every scored frame, with the frame's index in its video.
    pub add_by_frame: Vec<(usize, f64)>,
}

impl VideoScore {
    /// The recording the video is of: its sequence (`<sequence>.<camera>`), a 30 fps part
    /// (`..._part2`) counting as its base sequence.
    pub fn recording(&self) -> &str {
        let sequence = self
            .video
            .rsplit_once('.')
            .map_or(self.video.as_str(), |(s, _)| s);
        h2oca_data::split::base_sequence_name(sequence)
    }
}

/// A table cell: integers as they are, small values to four decimals, others to two.
fn cell(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e9 {
        format!("{v:.0}")
    } else if v.abs() < 1.0 {
        format!("{v:.4}")
    } else {
        format!("{v:.2}")
    }
}

/// `per_video.csv` and `per_video.md`: one row per video, method, mode and human input.
pub fn write_per_video(dir: &Path, rows: &[VideoScore]) -> Result<(), EvalError> {
    let Some(first) = rows.first() else {
        return Ok(());
    };
    let names: Vec<&str> = first.scores.columns().iter().map(|c| c.0).collect();
    let mut md = format!(
        "| video | method | mode | input | {} |\n|---|---|---|---|{}\n",
        names.join(" | "),
        "---:|".repeat(names.len())
    );
    let mut records = Vec::new();
    for r in rows {
        let values = r.scores.columns().map(|c| c.1);
        let mut record = vec![
            r.video.clone(),
            r.method.clone(),
            r.mode.clone(),
            r.input.clone(),
        ];
        record.extend(values.iter().map(|v| v.to_string()));
        records.push(record);
        md += &format!(
            "| {} | {} | {} | {} | {} |\n",
            r.video,
            r.method,
            r.mode,
            r.input,
            values.map(cell).join(" | ")
        );
    }
    let header: Vec<&str> = ["video", "method", "mode", "input"]
        .into_iter()
        .chain(names)
        .collect();
    write_records(&dir.join("per_video.csv"), &header, records)?;
    Ok(h2oca_io::write_text(&dir.join("per_video.md"), &md)?)
}

/// One method's scores in one mode: the mean of each metric over its videos and the mean's
/// 95 % bootstrap interval, resampling recordings (a sequence's cameras together).
#[derive(Debug, Clone, PartialEq)]
pub struct Means {
    pub videos: usize,
    pub mean: Scores,
    /// The interval's low and high ends, metric by metric ([`Scores::ci95`]).
    pub ci95: (Scores, Scores),
}

impl Means {
    /// The means of `scores`, one per video, `recordings[i]` being video `i`'s recording.
    pub fn of(scores: &[Scores], recordings: &[&str]) -> Self {
        Self {
            videos: scores.len(),
            mean: Scores::mean(scores),
            ci95: Scores::ci95(scores, recordings),
        }
    }
}

impl Serialize for Means {
    /// `{"videos": N, metric: mean, ..., metric_ci95: [low, high], ...}` (no interval for the
    /// summed `frames`).
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let columns = self.mean.columns();
        let (low, high) = (self.ci95.0.columns(), self.ci95.1.columns());
        let mut map = serializer.serialize_map(Some(2 * columns.len()))?;
        map.serialize_entry("videos", &self.videos)?;
        for (name, value) in columns {
            map.serialize_entry(name, &value)?;
        }
        for ((name, lo), (_, hi)) in low.into_iter().zip(high).filter(|c| c.0.0 != "frames") {
            map.serialize_entry(&format!("{name}_ci95"), &[lo, hi])?;
        }
        map.end()
    }
}

/// Every method's [`Means`] in every mode, for the first human input scored, and the same
/// for each other input: what `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Summary {
    /// The human input these means were scored with.
    pub input: String,
    /// `{method: {mode: means}}`.
    pub methods: BTreeMap<String, BTreeMap<String, Means>>,
    /// The other inputs' summaries, by input.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub other_inputs: BTreeMap<String, Summary>,
}

impl Summary {
    /// The means of `rows`, each over the videos of its method, mode and input; the first
    /// input of the rows leads.
    pub fn of(rows: &[VideoScore]) -> Self {
        let mut inputs: Vec<&str> = Vec::new();
        for r in rows {
            if !inputs.contains(&r.input.as_str()) {
                inputs.push(&r.input);
            }
        }
        let mut summaries = inputs.iter().map(|input| {
            let mut groups: BTreeMap<(&str, &str), Vec<&VideoScore>> = BTreeMap::new();
            for r in rows.iter().filter(|r| r.input == *input) {
                groups
                    .entry((r.method.as_str(), r.mode.as_str()))
                    .or_default()
                    .push(r);
            }
            let mut methods: BTreeMap<String, BTreeMap<String, Means>> = BTreeMap::new();
            for ((method, mode), videos) in groups {
                let scores: Vec<Scores> = videos.iter().map(|r| r.scores.clone()).collect();
                let recordings: Vec<&str> = videos.iter().map(|r| r.recording()).collect();
                methods
                    .entry(method.to_string())
                    .or_default()
                    .insert(mode.to_string(), Means::of(&scores, &recordings));
            }
            Summary {
                input: input.to_string(),
                methods,
                other_inputs: BTreeMap::new(),
            }
        });
        let mut first = summaries.next().unwrap_or_default();
        first.other_inputs = summaries.map(|s| (s.input.clone(), s)).collect();
        first
    }

    /// The summary of the human input `input`, when it was scored.
    pub fn input(&self, input: &str) -> Option<&Summary> {
        if self.input == input {
            Some(self)
        } else {
            self.other_inputs.get(input)
        }
    }

    /// Every input's summary, the leading one first.
    pub fn inputs(&self) -> impl Iterator<Item = &Summary> {
        std::iter::once(self).chain(self.other_inputs.values())
    }

    /// The means of `method` in `mode`.
    pub fn get(&self, method: &str, mode: &str) -> Option<&Means> {
        self.methods.get(method)?.get(mode)
    }

    /// Every mode of any method, in order.
    pub fn modes(&self) -> Vec<&str> {
        let mut modes: Vec<&str> = self
            .methods
            .values()
            .flat_map(|m| m.keys().map(String::as_str))
            .collect();
        modes.sort();
        modes.dedup();
        modes
    }

    /// `dir/summary.json`: `{"input", "methods": {NAME: {MODE: {"videos", metric: mean,
    /// metric_ci95: [lo, hi]}}}, "other_inputs": {INPUT: {...}}}`.
    pub fn write(&self, dir: &Path) -> Result<(), EvalError> {
        Ok(h2oca_io::write_text(
            &dir.join("summary.json"),
            &serde_json::to_string_pretty(self).expect("a summary serialises"),
        )?)
    }
}

/// A distinct colour per line.
fn colour(i: usize) -> RGBColor {
    const PALETTE: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    PALETTE[i % PALETTE.len()]
}

/// Lines on one chart: `(label, points)`, both axes from 0.
pub fn line_chart(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    (x_max, y_max): (f64, f64),
    lines: &[(String, Vec<(f64, f64)>)],
) -> Result<(), EvalError> {
    png(path, (900, 600), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max.max(1e-9), 0.0..y_max.max(1e-9))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FONT, 15))
            .draw()?;
        for (i, (label, points)) in lines.iter().enumerate() {
            let c = colour(i);
            chart
                .draw_series(LineSeries::new(points.iter().copied(), c.stroke_width(2)))?
                .label(label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .draw()
    })
}

/// For each mode, `add_recall_<mode>.png` (the fraction of frames with ADD under each threshold,
/// 0-10 cm, one line per method, every video's frames pooled) and `add_over_time_<mode>.png`
/// (the mean ADD over videos at each frame), of the rows of human input `input`; `suffix` ends
/// the file names (before `.png`) and the titles.
pub fn write_plots(
    dir: &Path,
    rows: &[VideoScore],
    input: &str,
    suffix: &str,
) -> Result<(), EvalError> {
    let rows: Vec<&VideoScore> = rows.iter().filter(|r| r.input == input).collect();
    let mut modes: Vec<&str> = rows.iter().map(|r| r.mode.as_str()).collect();
    modes.sort();
    modes.dedup();
    for mode in modes {
        let mut methods: Vec<&str> = rows
            .iter()
            .filter(|r| r.mode == mode)
            .map(|r| r.method.as_str())
            .collect();
        methods.sort();
        methods.dedup();
        let mut recall = Vec::new();
        let mut over_time = Vec::new();
        let mut longest: f64 = 1.0;
        let mut worst: f64 = 0.0;
        for method in methods {
            let of: Vec<&VideoScore> = rows
                .iter()
                .filter(|r| r.mode == mode && r.method == method)
                .copied()
                .collect();
            let mut errors: Vec<f64> = of
                .iter()
                .flat_map(|r| r.add_by_frame.iter().map(|e| e.1))
                .collect();
            errors.sort_by(f64::total_cmp);
            let n = errors.len().max(1) as f64;
            let curve = (0..=100)
                .map(|i| {
                    let tau = AUC_MAX_M * i as f64 / 100.0;
                    let below = errors.partition_point(|&e| e <= tau);
                    (100.0 * tau, 100.0 * below as f64 / n)
                })
                .collect();
            recall.push((method.to_string(), curve));
            let mut by_frame: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
            for r in &of {
                for &(t, e) in &r.add_by_frame {
                    let slot = by_frame.entry(t).or_insert((0.0, 0));
                    slot.0 += e;
                    slot.1 += 1;
                }
            }
            let line: Vec<(f64, f64)> = by_frame
                .into_iter()
                .map(|(t, (sum, k))| (t as f64, 100.0 * sum / k as f64))
                .collect();
            longest = line.iter().fold(longest, |m, p| m.max(p.0));
            worst = line.iter().fold(worst, |m, p| m.max(p.1));
            over_time.push((method.to_string(), line));
        }
        line_chart(
            &dir.join(format!("add_recall_{mode}{suffix}.png")),
            &format!("ADD recall, {mode}{suffix}"),
            ("ADD threshold (cm)", "frames under it (%)"),
            (100.0 * AUC_MAX_M, 100.0),
            &recall,
        )?;
        line_chart(
            &dir.join(format!("add_over_time_{mode}{suffix}.png")),
            &format!("mean ADD over time, {mode}{suffix}"),
            ("frame", "ADD (cm)"),
            (longest, worst * 1.05),
            &over_time,
        )?;
    }
    Ok(())
}

/// One run's training history: `(epoch, train loss, validation loss)` per epoch.
pub type History = Vec<(usize, f64, Option<f64>)>;

/// Training curves of named runs, on a log scale.
pub fn write_training_curves(path: &Path, runs: &[(String, History)]) -> Result<(), EvalError> {
    let mut lines = Vec::new();
    let (mut epochs, mut top): (f64, f64) = (1.0, f64::MIN);
    let mut bottom = f64::MAX;
    for (name, rows) in runs {
        let train: Vec<(f64, f64)> = rows.iter().map(|r| (r.0 as f64, r.1.log10())).collect();
        let val: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| r.2.map(|v| (r.0 as f64, v.log10())))
            .collect();
        for &(x, y) in train.iter().chain(&val) {
            epochs = epochs.max(x);
            top = top.max(y);
            bottom = bottom.min(y);
        }
        lines.push((format!("{name} train"), train));
        lines.push((format!("{name} validation"), val));
    }
    // Shift so the axis starts at zero: the chart shows log10(loss) - floor.
    let floor = bottom.floor();
    for (_, points) in &mut lines {
        for p in points.iter_mut() {
            p.1 -= floor;
        }
    }
    line_chart(
        path,
        &format!("training (log10 loss, 0 = 1e{floor})"),
        ("epoch", "log10 loss above the floor"),
        (epochs, (top - floor) * 1.05),
        &lines,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(video: &str, method: &str, input: &str, add_auc: f64) -> VideoScore {
        VideoScore {
            video: video.into(),
            method: method.into(),
            mode: "next-4".into(),
            input: input.into(),
            scores: Scores {
                frames: 10,
                add_auc,
                ..Scores::default()
            },
            add_by_frame: Vec::new(),
        }
    }

    #[test]
    fn per_video_rows_and_the_summary_keep_each_input_apart() {
        let rows = [
            row("Date03_Sub03_boxlarge.1", "hold", "clean", 40.0),
            row("Date03_Sub04_boxlarge.1", "hold", "clean", 60.0),
            row("Date03_Sub03_boxlarge.1", "hold", "regressor", 20.0),
        ];
        let dir = tempfile::tempdir().unwrap();
        write_per_video(dir.path(), &rows).unwrap();
        let text = std::fs::read_to_string(dir.path().join("per_video.csv")).unwrap();
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let header = reader.headers().unwrap().clone();
        let first: Vec<&str> = header.iter().take(4).collect();
        assert_eq!(first, ["video", "method", "mode", "input"]);
        assert_eq!(header.len(), 4 + Scores::default().columns().len());
        let records: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
        assert_eq!(records.len(), 3);
        assert_eq!(&records[2][3], "regressor");

        let summary = Summary::of(&rows);
        assert_eq!(summary.input, "clean");
        let clean = summary.get("hold", "next-4").unwrap();
        assert_eq!(
            (clean.videos, clean.mean.add_auc, clean.mean.frames),
            (2, 50.0, 20)
        );
        let (lo, hi) = (clean.ci95.0.add_auc, clean.ci95.1.add_auc);
        assert!(
            (40.0..=50.0).contains(&lo) && (50.0..=60.0).contains(&hi),
            "{lo} {hi}"
        );
        let regressor = summary.input("regressor").unwrap();
        assert_eq!(regressor.get("hold", "next-4").unwrap().mean.add_auc, 20.0);
        let json = serde_json::to_value(&summary).unwrap();
        assert_eq!(json["methods"]["hold"]["next-4"]["add_auc_ci95"][0], lo);
        // One recording: no interval.
        assert!(
            regressor
                .get("hold", "next-4")
                .unwrap()
                .ci95
                .0
                .add_auc
                .is_nan()
        );
        let parts = row("Date02_Sub02_toolbox_part2.0", "hold", "clean", 1.0);
        assert_eq!(parts.recording(), "Date02_Sub02_toolbox");
        assert_eq!(
            json["other_inputs"]["regressor"]["methods"]["hold"]["next-4"]["videos"],
            1
        );
        assert!(
            json["methods"]["hold"]["next-4"]
                .get("frames_ci95")
                .is_none()
        );
    }
}
