//! The ablation of thesis Table 4.1: H2O-CA trained with the next-frame loss, with the next-4
//! loss and chained, and the encoder-only baseline; then the ingredients that make it track
//! recursively (anchor inputs, the gate), each on and off. Every setup on the same data with the
//! same settings, scored at n=1, n=4 and recursively, with clean and with regressor-like human
//! input, with the drift (mean ADD 1 s, 3 s and 10 s after the hot start) beside the AUCs.

use std::path::PathBuf;

use h2oca_data::calib::Cameras;
use h2oca_eval::report::{self, Block};
use h2oca_model::h2oca::GATE_DIP;
use h2oca_model::train::{TrainConfig, Variant};
use h2oca_track::Mode;
use serde::Serialize;

use crate::evaluate::{Baselines, EvalSettings, Evaluation, evaluate};
use crate::run::Members;
use crate::train::train_or_resume;
use crate::training::SharedTraining;
use crate::video::HumanInput;
use crate::{PipelineError, Progress, Result, output_folder};
use h2oca_eval::table::write_csv;

/// One setup: its run folder, how it trains, its name in the table, which of the network's
/// additions it has (see `H2ocaConfig::anchor_inputs`, `gate` and `hindsight`), whether it
/// trains on the late copies too (`TrainConfig::lagged_copies`), whether the gate's `Free`
/// frames move by body anchors only (`H2ocaConfig::free_motion` off), how many networks it
/// trains with other seeds (`RunConfig::ensemble`) and how they track together
/// (`RunConfig::members`), over how many frames each side the carrying body frames are
/// averaged (`H2ocaConfig::carry_smoothing`), from which share of both hands' probability
/// one hand carries the object instead (`H2ocaConfig::one_hand_share`, 1 off), and whether
/// the nearer hand carries it instead when the other is far from it
/// (`H2ocaConfig::uneven_hands`), how much the windows before the one a frame is first
/// masked in weigh in the gate's decision for it (`H2ocaConfig::gate_horizon_weight`), and
/// how many frames before its confirmation a grasp by both hands is made
/// (`H2ocaConfig::grasp_lag`, 0 at the closest approach), whether a grasp at a closest
/// approach is looked for since the object came to rest (`H2ocaConfig::grasp_since_rest`),
/// from which probability of rest a moving object is put down (`H2ocaConfig::put_down`),
/// whether its late copies carry a regressor's error on the person
/// (`TrainConfig::noisy_late_copies`), whether a second gate that reads the person alone
/// puts objects down (`H2ocaConfig::body_gate`), and below which motion of the gate it may
/// (`H2ocaConfig::release_dip`).
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    pub folder: &'static str,
    pub variant: Variant,
    pub label: &'static str,
    pub anchor_inputs: bool,
    pub gate: bool,
    pub lagged: bool,
    pub hindsight: bool,
    pub bodies_only: bool,
    pub ensemble: usize,
    pub members: Members,
    pub carry_smoothing: usize,
    pub one_hand_share: f32,
    pub uneven_hands: bool,
    pub gate_horizon_weight: f32,
    pub grasp_lag: usize,
    pub grasp_since_rest: bool,
    pub put_down: f64,
    pub noisy_late_copies: bool,
    pub body_gate: bool,
    pub release_dip: f64,
}

impl Setup {
    const fn thesis(folder: &'static str, variant: Variant, label: &'static str) -> Self {
        Self {
            folder,
            variant,
            label,
            anchor_inputs: false,
            gate: false,
            lagged: false,
            hindsight: false,
            bodies_only: false,
            ensemble: 1,
            members: Members::Vote,
            carry_smoothing: 0,
            one_hand_share: 1.0,
            uneven_hands: false,
            gate_horizon_weight: 0.0,
            grasp_lag: 0,
            grasp_since_rest: false,
            put_down: FIRST_PUT_DOWN,
            noisy_late_copies: false,
            body_gate: false,
            release_dip: GATE_DIP,
        }
    }

    /// A setup of one network with the ingredients `[anchor inputs, gate, late copies,
    /// hindsight, bodies only]` on or off.
    const fn ingredients(folder: &'static str, label: &'static str, on: [bool; 5]) -> Self {
        Self {
            folder,
            variant: Variant::H2oca,
            label,
            anchor_inputs: on[0],
            gate: on[1],
            lagged: on[2],
            hindsight: on[3],
            bodies_only: on[4],
            ensemble: 1,
            members: Members::Vote,
            carry_smoothing: 0,
            one_hand_share: 1.0,
            uneven_hands: false,
            gate_horizon_weight: 0.0,
            grasp_lag: 0,
            grasp_since_rest: false,
            put_down: FIRST_PUT_DOWN,
            noisy_late_copies: false,
            body_gate: false,
            release_dip: GATE_DIP,
        }
    }

    /// This setup with `ensemble` networks averaged and the carrying body frames smoothed over
    /// `carry_smoothing` frames each side.
    const fn with(
        self,
        folder: &'static str,
        label: &'static str,
        ensemble: usize,
        carry_smoothing: usize,
    ) -> Self {
        Self {
            folder,
            label,
            ensemble,
            carry_smoothing,
            ..self
        }
    }

    /// This setup tracking with the one of its networks that tracks the validation split best.
    const fn best_on_validation(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            members: Members::BestOnValidation,
            ..self
        }
    }

    /// This setup with one hand carrying the object where the gate doubts it from both.
    const fn one_hand_over_both(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            one_hand_share: h2oca_model::h2oca::ONE_HAND_SHARE,
            ..self
        }
    }

    /// This setup with the nearer hand carrying the object where the gate gives both but the
    /// other wrist is far from it.
    const fn nearer_hand_when_uneven(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            uneven_hands: true,
            ..self
        }
    }

    /// This setup with a grasp by both hands made the frame before the gate's confirmation
    /// began.
    const fn grasp_before_confirmation(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            grasp_lag: h2oca_model::h2oca::GRASP_LAG,
            ..self
        }
    }

    /// This setup with a grasp at a closest approach looked for since the object came to
    /// rest.
    const fn grasp_since_rest(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            grasp_since_rest: true,
            ..self
        }
    }

    /// This setup with a moving object put down only when the gate is sure it rests.
    const fn sure_put_down(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            put_down: h2oca_model::h2oca::PUT_DOWN,
            ..self
        }
    }

    /// This setup with a regressor's error on its late copies' person.
    const fn noisy_late_copies(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            noisy_late_copies: true,
            ..self
        }
    }

    /// This setup with its ensemble's networks voting.
    const fn voting(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            members: Members::Vote,
            ..self
        }
    }

    /// This setup with a body gate.
    const fn body_gate(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            body_gate: true,
            ..self
        }
    }

    /// This setup with its body gate putting a carried object down after the gate's motion
    /// dipped below `release_dip`.
    const fn released_below(
        self,
        folder: &'static str,
        label: &'static str,
        release_dip: f64,
    ) -> Self {
        Self {
            folder,
            label,
            release_dip,
            ..self
        }
    }

    /// This setup with a grasp by both hands made `grasp_lag` frames back.
    const fn grasp_lag(self, folder: &'static str, label: &'static str, grasp_lag: usize) -> Self {
        Self {
            folder,
            label,
            grasp_lag,
            ..self
        }
    }

    /// This setup with the gate deciding each frame from every window that predicted it.
    const fn gate_over_windows(self, folder: &'static str, label: &'static str) -> Self {
        Self {
            folder,
            label,
            gate_horizon_weight: h2oca_model::h2oca::GATE_HORIZON_WEIGHT,
            ..self
        }
    }
}

/// The put-down probability the gate was first chosen with, before the grasp was made in
/// hindsight: every row before the last has it.
const FIRST_PUT_DOWN: f64 = 0.85;

/// The chosen network with a grasp at a closest approach looked for since the rest.
const SINCE_REST: Setup = GRASP.grasp_since_rest(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest",
    "+ grasp since the rest",
);

/// The chosen network with a grasp by both hands made before its confirmation.
const GRASP: Setup = WINDOWS.grasp_before_confirmation(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp",
    "+ grasp before the confirmation",
);

/// The chosen network with the gate deciding each frame from every window that predicted it.
const WINDOWS: Setup = UNEVEN.gate_over_windows(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows",
    "+ gate over its windows",
);

/// The chosen network with the nearer hand carrying where the hands are uneven.
const UNEVEN: Setup = ONE_HAND.nearer_hand_when_uneven(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven",
    "+ nearer hand when uneven",
);

/// The chosen network with one hand carrying where the gate doubts both.
const ONE_HAND: Setup = BEST.one_hand_over_both(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand",
    "+ one hand over both",
);

/// The chosen network of the smoothed ensemble.
const BEST: Setup = SMOOTHED.best_on_validation(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best",
    "+ best of 3 on validation",
);

/// The ensemble with its carry smoothed, its networks voting.
const SMOOTHED: Setup = BODIES_ONLY.with(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed",
    "+ smoothed carry",
    crate::training::DEMO_ENSEMBLE,
    1,
);

/// One network with every ingredient of the network itself on.
const BODIES_ONLY: Setup = Setup::ingredients(
    "anchor-inputs-gate-lagged-hindsight-bodies",
    "+ body anchors only",
    [true, true, true, true, true],
);

/// The chosen network putting an object down only when the gate is sure it rests.
const SURE_PUT_DOWN: Setup = SINCE_REST.sure_put_down(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down",
    "+ put down when sure",
);

/// The chosen network with a body gate.
const BODY_GATE: Setup = NOISY_LATE.body_gate(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate",
    "+ body gate",
);

/// The body gate's ensemble with its networks voting.
const VOTING: Setup = BODY_GATE.voting(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote",
    "+ networks voting",
);

/// The chosen network with a regressor's error on its late copies' person.
const NOISY_LATE: Setup = SURE_PUT_DOWN.noisy_late_copies(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy",
    "+ noisy late copies",
);

/// The voting ensemble with its carry smoothed over the demo's frames.
const SMOOTHED_2: Setup = VOTING.with(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote-smoothed-2",
    "+ carry smoothed over 2 frames",
    crate::training::DEMO_ENSEMBLE,
    crate::training::DEMO_CARRY_SMOOTHING,
);

/// The voting ensemble with its body gate releasing after the demo's dip.
const RELEASED: Setup = SMOOTHED_2.released_below(
    "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote-smoothed-2-release-dip",
    "+ released below gate motion 0.7",
    crate::training::DEMO_RELEASE_DIP,
);

pub const SETUPS: [Setup; 25] = [
    Setup::thesis(
        "next-frame-loss",
        Variant::NextFrame,
        "H2O-CA w/ next-frame loss",
    ),
    Setup::thesis("next-4-loss", Variant::H2oca, "H2O-CA (next-4 loss)"),
    Setup::thesis("chain", Variant::Chain, "H2O-CA chain"),
    Setup::thesis("encoder-only", Variant::Encoder, "H2O-Encoder"),
    Setup::ingredients(
        "anchor-inputs",
        "+ anchor inputs",
        [true, false, false, false, false],
    ),
    Setup::ingredients("gate", "+ gate", [false, true, false, false, false]),
    Setup::ingredients(
        "anchor-inputs-gate",
        "+ anchor inputs + gate",
        [true, true, false, false, false],
    ),
    Setup::ingredients(
        "anchor-inputs-gate-lagged",
        "+ late copies",
        [true, true, true, false, false],
    ),
    Setup::ingredients(
        "anchor-inputs-gate-lagged-hindsight",
        "+ late copies + hindsight",
        [true, true, true, true, false],
    ),
    BODIES_ONLY,
    BODIES_ONLY.with(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble",
        "+ ensemble of 3",
        crate::training::DEMO_ENSEMBLE,
        0,
    ),
    SMOOTHED,
    BEST,
    ONE_HAND,
    UNEVEN,
    WINDOWS,
    GRASP,
    SINCE_REST,
    SURE_PUT_DOWN,
    NOISY_LATE,
    BODY_GATE,
    VOTING,
    SMOOTHED_2,
    RELEASED,
    RELEASED.grasp_lag(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote-smoothed-2-release-dip-grasp-lag-5",
        "+ grasp by both hands 5 frames back (default)",
        crate::training::DEMO_GRASP_LAG,
    ),
];

/// The modes scored, with the table's name for each.
const MODES: [(Mode, &str); 3] = [
    (Mode::Next(1), "1"),
    (Mode::Next(4), "4"),
    (Mode::Recursive, "recursive"),
];

/// What to ablate: a dataset, the shared training settings, the cameras, the output folder.
#[derive(Debug, Clone)]
pub struct AblateSettings {
    pub data: PathBuf,
    pub out: PathBuf,
    pub training: SharedTraining,
    /// The cameras trained and scored on (the training settings' when `None`; the thesis used
    /// camera 3 alone).
    pub cameras: Option<Cameras>,
}

/// One row of the table: a setup in a mode with a human input (`ablation.csv`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AblationRow {
    pub setup: String,
    pub next_n: String,
    pub input: String,
    pub add_auc: f64,
    pub adds_auc: f64,
    pub cd_cm: f64,
    pub trans_err_cm: f64,
    pub rot_err_deg: f64,
    /// The drift: mean ADD 1 s, 3 s and 10 s after the hot start, cm.
    pub add_1s_cm: f64,
    pub add_3s_cm: f64,
    pub add_10s_cm: f64,
}

/// What the ablation measured.
#[derive(Debug, Clone)]
pub struct Ablation {
    pub rows: Vec<AblationRow>,
    pub evaluation: Evaluation,
    pub markdown: PathBuf,
    pub csv: PathBuf,
}

/// Trains every setup (resuming the runs already in `out/runs`), scores them on the test split
/// and writes `ablation.md` and `ablation.csv`.
pub fn ablate(settings: &AblateSettings, progress: Progress) -> Result<Ablation> {
    output_folder(&settings.out)?;
    let runs = settings.out.join("runs");
    let mut models = Vec::new();
    let mut cameras = Cameras::All;
    for setup in SETUPS {
        let run = runs.join(setup.folder);
        let mut config = settings
            .training
            .run_config(setup.variant, settings.cameras.as_ref())?;
        config.train.model.anchor_inputs = setup.anchor_inputs;
        config.train.model.gate = setup.gate;
        config.train.model.hindsight = setup.hindsight;
        config.train.model.free_motion = !setup.bodies_only;
        config.ensemble = setup.ensemble;
        config.members = setup.members;
        config.train.model.carry_smoothing = setup.carry_smoothing;
        config.train.model.one_hand_share = setup.one_hand_share;
        config.train.model.uneven_hands = setup.uneven_hands;
        config.train.model.gate_horizon_weight = setup.gate_horizon_weight;
        config.train.model.grasp_lag = setup.grasp_lag;
        config.train.model.grasp_since_rest = setup.grasp_since_rest;
        config.train.model.put_down = setup.put_down;
        config.train.noisy_late_copies = setup.noisy_late_copies;
        config.train.model.body_gate = setup.body_gate;
        config.train.model.release_dip = setup.release_dip;
        if !setup.lagged {
            config.train.lagged_copies.clear();
        } else if config.train.lagged_copies.is_empty() {
            config.train.lagged_copies = TrainConfig::default().lagged_copies;
        }
        progress.note(format_args!(
            "training {} in {}",
            setup.label,
            run.display()
        ));
        train_or_resume(&settings.data, &run, &config, progress)?;
        cameras = config.cameras;
        models.push(run);
    }
    let eval = EvalSettings {
        baselines: Baselines::none(),
        modes: MODES.iter().map(|m| m.0).collect(),
        renders: false,
        inputs: HumanInput::ALL.to_vec(),
        cameras: cameras.clone(),
        ..EvalSettings::new(&settings.data, models, settings.out.join("eval"))
    };
    let evaluation = evaluate(&eval, progress)?;

    let mut rows = Vec::new();
    for (setup, method) in SETUPS.iter().zip(&evaluation.networks) {
        for (mode, n) in MODES {
            for input in HumanInput::ALL {
                let means = evaluation
                    .summary
                    .input(input.name())
                    .and_then(|summary| summary.get(method, &mode.to_string()))
                    .ok_or_else(|| {
                        PipelineError::unusable(
                            &eval.out,
                            format!(
                                "no scores for {method} in {mode} with {} input",
                                input.name()
                            ),
                        )
                    })?;
                let s = &means.mean;
                rows.push(AblationRow {
                    setup: setup.label.to_string(),
                    next_n: n.to_string(),
                    input: input.name().to_string(),
                    add_auc: s.add_auc,
                    adds_auc: s.adds_auc,
                    cd_cm: s.cd_cm,
                    trans_err_cm: s.trans_err_cm,
                    rot_err_deg: s.rot_err_deg,
                    add_1s_cm: 100.0 * s.add_1s_m,
                    add_3s_cm: 100.0 * s.add_3s_m,
                    add_10s_cm: 100.0 * s.add_10s_m,
                });
            }
        }
    }
    let csv = settings.out.join("ablation.csv");
    write_csv(&csv, &rows)?;
    let markdown = settings.out.join("ablation.md");
    let text = report::markdown(&blocks(settings, &cameras, &rows));
    h2oca_io::write_text(&markdown, &text)?;
    Ok(Ablation {
        rows,
        evaluation,
        markdown,
        csv,
    })
}

/// The Markdown page: the table (metrics to two decimals, clean and regressor input side by
/// side) and the settings.
fn blocks(settings: &AblateSettings, cameras: &Cameras, rows: &[AblationRow]) -> Vec<Block> {
    let metrics = [
        "ADD AUC %",
        "ADD-S AUC %",
        "CD cm",
        "trans cm",
        "rot deg",
        "ADD 1 s cm",
        "ADD 3 s cm",
        "ADD 10 s cm",
    ];
    let mut head = vec!["setup".to_string(), "next-n".to_string()];
    for metric in metrics {
        for input in HumanInput::ALL {
            head.push(format!("{metric} {}", input.name()));
        }
    }
    let values = |r: &AblationRow| {
        [
            r.add_auc,
            r.adds_auc,
            r.cd_cm,
            r.trans_err_cm,
            r.rot_err_deg,
            r.add_1s_cm,
            r.add_3s_cm,
            r.add_10s_cm,
        ]
    };
    // The rows come in groups of one setup and mode, an input each.
    let cells = rows
        .chunks(HumanInput::ALL.len())
        .map(|group| {
            let mut row = vec![group[0].setup.clone(), group[0].next_n.clone()];
            for k in 0..metrics.len() {
                row.extend(group.iter().map(|r| format!("{:.2}", values(r)[k])));
            }
            row
        })
        .collect();
    let cameras = match cameras {
        Cameras::All => String::new(),
        Cameras::OnePerSequence => " (one camera a sequence)".into(),
        Cameras::Only(_) => format!(" (cameras {cameras})"),
    };
    vec![
        Block::Heading(
            1,
            "Ablation (thesis Table 4.1, and what makes H2O-CA track)".into(),
        ),
        Block::Paragraph(format!(
            "Each setup trained on the training split of `{}` with the settings below and \
             scored on its test split{cameras}: n=1 and n=4 reset the object to the ground truth \
             every n frames, recursive never does; clean human input is the dataset's, \
             regressor input has an avatar regressor's error added (TRACE's on BEHAVE). \
             Measured by this run; per video: eval/per_video.md.",
            settings.data.display(),
        )),
        Block::Table(head, cells),
        Block::Code(settings.training.toml.clone()),
    ]
}
