//! A report as a list of blocks, written both as Markdown and as a standalone HTML page.

use std::path::Path;

use crate::EvalError;

/// One piece of a report.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    Heading(usize, String),
    Paragraph(String),
    /// Column names and rows of cells.
    Table(Vec<String>, Vec<Vec<String>>),
    /// A picture beside the report (relative path) and its caption.
    Image(String, String),
    /// Text shown as it is (commands).
    Code(String),
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

pub fn markdown(blocks: &[Block]) -> String {
    let mut out = String::new();
    for b in blocks {
        match b {
            Block::Heading(level, text) => out += &format!("{} {text}\n\n", "#".repeat(*level)),
            Block::Paragraph(text) => out += &format!("{text}\n\n"),
            Block::Table(head, rows) => {
                out += &format!("| {} |\n|{}\n", head.join(" | "), "---|".repeat(head.len()));
                for r in rows {
                    out += &format!("| {} |\n", r.join(" | "));
                }
                out += "\n";
            }
            Block::Image(path, caption) => out += &format!("![{caption}]({path})\n\n"),
            Block::Code(text) => out += &format!("```\n{text}\n```\n\n"),
        }
    }
    out
}

pub fn html(title: &str, blocks: &[Block]) -> String {
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;line-height:1.4}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;\
         text-align:right}}th{{background:#f2f2f2}}td:first-child,th:first-child{{text-align:left}}\
         img{{max-width:100%}}pre{{background:#f6f6f6;padding:8px}}</style></head><body>\n",
        escape(title)
    );
    for b in blocks {
        match b {
            Block::Heading(level, text) => {
                out += &format!("<h{level}>{}</h{level}>\n", escape(text))
            }
            Block::Paragraph(text) => {
                out += &format!("<p>{}</p>\n", escape(text).replace("**", ""))
            }
            Block::Table(head, rows) => {
                out += "<table><tr>";
                for h in head {
                    out += &format!("<th>{}</th>", escape(h));
                }
                out += "</tr>\n";
                for r in rows {
                    out += "<tr>";
                    for c in r {
                        let bold = c.starts_with("**") && c.ends_with("**") && c.len() > 4;
                        let text = escape(c.trim_matches('*'));
                        out += &if bold {
                            format!("<td><b>{text}</b></td>")
                        } else {
                            format!("<td>{text}</td>")
                        };
                    }
                    out += "</tr>\n";
                }
                out += "</table>\n";
            }
            Block::Image(path, caption) => {
                out += &format!(
                    "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
                    escape(path),
                    escape(caption),
                    escape(caption)
                )
            }
            Block::Code(text) => out += &format!("<pre>{}</pre>\n", escape(text)),
        }
    }
    out + "</body></html>\n"
}

/// `report.md` and `report.html` in `dir`, only when every picture they show is there (a page
/// with a broken image is refused, naming it).
pub fn write(dir: &Path, title: &str, blocks: &[Block]) -> Result<(), EvalError> {
    let missing: Vec<&str> = blocks
        .iter()
        .filter_map(|b| match b {
            Block::Image(path, _) if !dir.join(path).is_file() => Some(path.as_str()),
            _ => None,
        })
        .collect();
    if !missing.is_empty() {
        return Err(EvalError::Draw {
            path: dir.join("report.html"),
            why: format!(
                "it would show files that are not there: {}",
                missing.join(", ")
            ),
        });
    }
    let mut all = vec![Block::Heading(1, title.to_string())];
    all.extend_from_slice(blocks);
    for (name, text) in [
        ("report.md", markdown(&all)),
        ("report.html", html(title, &all)),
    ] {
        h2oca_io::write_text(&dir.join(name), &text)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_and_images_in_both_forms() {
        let blocks = vec![
            Block::Heading(2, "Results".into()),
            Block::Table(
                vec!["method".into(), "ADD".into()],
                vec![vec!["a<b".into(), "**1.5**".into()]],
            ),
            Block::Image("p.png".into(), "a plot".into()),
        ];
        let md = markdown(&blocks);
        assert!(md.contains("## Results\n"));
        assert!(md.contains("| method | ADD |\n|---|---|\n| a<b | **1.5** |"));
        assert!(md.contains("![a plot](p.png)"));
        let page = html("T", &blocks);
        assert!(page.contains("<td>a&lt;b</td><td><b>1.5</b></td>"));
        assert!(page.contains("<img src=\"p.png\""));
        assert!(page.ends_with("</html>\n"));
    }

    #[test]
    fn a_report_showing_a_missing_picture_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let blocks = vec![
            Block::Image("plots/p.png".into(), "a plot".into()),
            Block::Image("a.gif".into(), "an animation".into()),
        ];
        std::fs::create_dir(dir.path().join("plots")).unwrap();
        std::fs::write(dir.path().join("plots/p.png"), b"png").unwrap();
        let err = write(dir.path(), "T", &blocks).unwrap_err().to_string();
        assert!(err.contains("a.gif") && !err.contains("p.png,"), "{err}");
        assert!(!dir.path().join("report.html").exists());
        std::fs::write(dir.path().join("a.gif"), b"gif").unwrap();
        write(dir.path(), "T", &blocks).unwrap();
        let page = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
        // Every src the page names is a file beside it.
        for src in page.split("src=\"").skip(1) {
            let file = &src[..src.find('"').unwrap()];
            assert!(dir.path().join(file).is_file(), "{file}");
        }
        assert_eq!(page.matches("src=\"").count(), 2);
    }
}
