//! What the subcommands print: results on stdout.

use std::path::Path;

use h2oca_pipeline::evaluate::Evaluation;

/// Writes a result to stdout; a reader that went away (`| head`) is not an error.
pub fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let written = out.write_all(text.as_bytes()).and_then(|()| {
        if text.ends_with('\n') {
            Ok(())
        } else {
            out.write_all(b"\n")
        }
    });
    match written.and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// An evaluation's means per method and mode, and the networks' tracking speeds.
pub fn evaluation(e: &Evaluation, out: &Path) -> String {
    let mut text = format!("{} videos -> {}\n", e.videos, out.display());
    for summary in e.summary.inputs() {
        text += &format!(
            "{} human input\n\
             method              mode        ADD AUC % [95 % CI]     ADD-S AUC %  \
             AUC 50cm %  CD cm   trans cm  rot deg\n",
            summary.input
        );
        for (method, modes) in &summary.methods {
            for (mode, means) in modes {
                let (m, lo, hi) = (&means.mean, &means.ci95.0, &means.ci95.1);
                let interval = if lo.add_auc.is_finite() && hi.add_auc.is_finite() {
                    format!("[{:.2}, {:.2}]", lo.add_auc, hi.add_auc)
                } else {
                    "-".to_string()
                };
                text += &format!(
                    "{method:<19} {mode:<11} {:>9.2} {interval:<14} {:>11.2}  {:>10.2}  \
                     {:>6.2}  {:>8.2}  {:>7.2}\n",
                    m.add_auc, m.adds_auc, m.add_auc_50cm, m.cd_cm, m.trans_err_cm, m.rot_err_deg
                );
            }
        }
    }
    text += "tracking speed (the networks, every video batched)\n";
    for s in &e.speeds {
        text += &format!("  {} {}: {s}\n", s.method, s.mode);
    }
    text
}
