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

/// `report.md` and `report.html` in `dir`.
pub fn write(dir: &Path, title: &str, blocks: &[Block]) -> Result<(), EvalError> {
    let mut all = vec![Block::Heading(1, title.to_string())];
    all.extend_from_slice(blocks);
    for (name, text) in [
        ("report.md", markdown(&all)),
        ("report.html", html(title, &all)),
    ] {
        h2oca_io::write_atomic(&dir.join(name), |w| {
            std::io::Write::write_all(w, text.as_bytes())
        })?;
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
}
