//! The header of an `.npy` array (NumPy's format v1-v3): magic, version, length and a Python
//! dict literal with `descr`, `fortran_order` and `shape`.
//!
//! Read by hand rather than by npyz's general Python-literal grammar, which took 30 µs per
//! array (a sixth of reading a sequence); the dtype string is still npyz's `TypeStr`.

use std::io::Read;

use npyz::{ParseTypeStrError, TypeStr};
use thiserror::Error;

/// What an array's header says.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub descr: Descr,
    pub fortran_order: bool,
    pub shape: Vec<usize>,
}

/// The `descr` entry: a plain type string, or the text of anything else (a structured dtype).
#[derive(Debug, Clone, PartialEq)]
pub enum Descr {
    Plain(TypeStr),
    Other(String),
}

/// What is wrong with a header. The reasons are in the messages rather than `source`s, as in
/// [`IoError`](crate::IoError): a chain would say them twice.
#[derive(Debug, Error)]
pub enum HeaderError {
    #[error("no header ({0})")]
    NoHeader(std::io::Error),
    #[error("not an .npy array (no \\x93NUMPY magic)")]
    NoMagic,
    #[error("format version {major}.{minor} (expected 1 to 3)")]
    Version { major: u8, minor: u8 },
    /// The header's length could not be read.
    #[error("{0}")]
    NoLength(std::io::Error),
    #[error("a header of {0} bytes")]
    TooLong(usize),
    #[error("truncated header ({0})")]
    Truncated(std::io::Error),
    #[error("the header is not text")]
    NotText,
    #[error("dtype `{dtype}`: {why}")]
    DType {
        dtype: String,
        why: ParseTypeStrError,
    },
    #[error("unknown key `{0}`")]
    UnknownKey(String),
    #[error("no `{0}`")]
    MissingKey(&'static str),
    /// Something other than the punctuation `expected`; `at` is the text there.
    #[error("expected `{expected}` at `{at}`")]
    Expected { expected: char, at: String },
    #[error("expected a quoted string at `{0}`")]
    NotAString(String),
    #[error("an unterminated string")]
    Unterminated,
    #[error("an escape in `{0}`")]
    Escape(String),
    #[error("expected True or False at `{0}`")]
    NotABool(String),
    #[error("expected a dimension at `{0}`")]
    NotADimension(String),
    #[error("expected a dtype at `{0}`")]
    NotADType(String),
}

const MAGIC: &[u8] = b"\x93NUMPY";

/// The longest header accepted (NumPy itself refuses headers over 10 kB unless asked).
const MAX_HEADER: usize = 1 << 20;

/// Reads the header from the start of an `.npy` stream, leaving `r` at the first data byte.
pub fn read(r: &mut impl Read) -> Result<Header, HeaderError> {
    let mut start = [0u8; 8];
    r.read_exact(&mut start).map_err(HeaderError::NoHeader)?;
    if &start[..6] != MAGIC {
        return Err(HeaderError::NoMagic);
    }
    let len = match start[6] {
        1 => {
            let mut b = [0u8; 2];
            r.read_exact(&mut b).map_err(HeaderError::NoLength)?;
            usize::from(u16::from_le_bytes(b))
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            r.read_exact(&mut b).map_err(HeaderError::NoLength)?;
            u32::from_le_bytes(b) as usize
        }
        major => {
            return Err(HeaderError::Version {
                major,
                minor: start[7],
            });
        }
    };
    if len > MAX_HEADER {
        return Err(HeaderError::TooLong(len));
    }
    let mut text = vec![0u8; len];
    r.read_exact(&mut text).map_err(HeaderError::Truncated)?;
    let text = String::from_utf8(text).map_err(|_| HeaderError::NotText)?;
    parse(&text)
}

/// Parses the dict literal, in any key order, quoting and spacing Python allows.
pub fn parse(text: &str) -> Result<Header, HeaderError> {
    let mut p = Parser {
        rest: text.trim_start(),
    };
    let (mut descr, mut fortran_order, mut shape) = (None, None, None);
    p.expect('{')?;
    while !p.eat('}') {
        let key = p.string()?;
        p.expect(':')?;
        match key.as_str() {
            "descr" => {
                descr = Some(if p.peek() == Some('\'') || p.peek() == Some('"') {
                    let s = p.string()?;
                    Descr::Plain(
                        s.parse()
                            .map_err(|why| HeaderError::DType { dtype: s, why })?,
                    )
                } else {
                    Descr::Other(p.balanced()?.to_string())
                })
            }
            "fortran_order" => fortran_order = Some(p.boolean()?),
            "shape" => shape = Some(p.tuple()?),
            other => return Err(HeaderError::UnknownKey(other.to_string())),
        }
        if !p.eat(',') {
            p.expect('}')?;
            break;
        }
    }
    Ok(Header {
        descr: descr.ok_or(HeaderError::MissingKey("descr"))?,
        fortran_order: fortran_order.ok_or(HeaderError::MissingKey("fortran_order"))?,
        shape: shape.ok_or(HeaderError::MissingKey("shape"))?,
    })
}

struct Parser<'a> {
    rest: &'a str,
}

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<char> {
        self.rest.chars().next()
    }

    fn advance(&mut self, bytes: usize) {
        self.rest = self.rest[bytes..].trim_start();
    }

    fn eat(&mut self, c: char) -> bool {
        let found = self.peek() == Some(c);
        if found {
            self.advance(c.len_utf8());
        }
        found
    }

    fn expect(&mut self, c: char) -> Result<(), HeaderError> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(HeaderError::Expected {
                expected: c,
                at: self.excerpt(),
            })
        }
    }

    fn excerpt(&self) -> String {
        self.rest.chars().take(20).collect()
    }

    /// A quoted string without escapes (dtype strings and keys have none).
    fn string(&mut self) -> Result<String, HeaderError> {
        let quote = self
            .peek()
            .filter(|&c| c == '\'' || c == '"')
            .ok_or_else(|| HeaderError::NotAString(self.excerpt()))?;
        let body = &self.rest[1..];
        let end = body.find(quote).ok_or(HeaderError::Unterminated)?;
        let s = body[..end].to_string();
        if s.contains('\\') {
            return Err(HeaderError::Escape(s));
        }
        self.advance(end + 2);
        Ok(s)
    }

    fn boolean(&mut self) -> Result<bool, HeaderError> {
        for (word, value) in [("True", true), ("False", false)] {
            if let Some(after) = self.rest.strip_prefix(word) {
                self.rest = after.trim_start();
                return Ok(value);
            }
        }
        Err(HeaderError::NotABool(self.excerpt()))
    }

    /// A tuple of non-negative integers: `()`, `(3,)`, `(2, 3)`, trailing comma optional.
    fn tuple(&mut self) -> Result<Vec<usize>, HeaderError> {
        self.expect('(')?;
        let mut dims = Vec::new();
        while !self.eat(')') {
            let digits = self.rest.bytes().take_while(u8::is_ascii_digit).count();
            let dim = self.rest[..digits]
                .parse()
                .map_err(|_| HeaderError::NotADimension(self.excerpt()))?;
            dims.push(dim);
            self.advance(digits);
            if !self.eat(',') {
                self.expect(')')?;
                break;
            }
        }
        Ok(dims)
    }

    /// A bracketed value (a structured dtype's list), returned as written.
    fn balanced(&mut self) -> Result<&'a str, HeaderError> {
        let mut depth = 0usize;
        for (i, c) in self.rest.char_indices() {
            match c {
                '[' | '(' | '{' => depth += 1,
                ']' | ')' | '}' if depth > 0 => {
                    depth -= 1;
                    if depth == 0 {
                        let value = &self.rest[..=i];
                        self.advance(i + 1);
                        return Ok(value);
                    }
                }
                _ if depth == 0 => break,
                _ => {}
            }
        }
        Err(HeaderError::NotADType(self.excerpt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(s: &str) -> Descr {
        Descr::Plain(s.parse().unwrap())
    }

    #[test]
    fn numpy_headers_in_any_spelling() {
        let numpy = "{'descr': '<f4', 'fortran_order': False, 'shape': (1408, 156), }          \n";
        assert_eq!(
            parse(numpy).unwrap(),
            Header {
                descr: plain("<f4"),
                fortran_order: false,
                shape: vec![1408, 156]
            }
        );
        let other = "{ \"shape\":(3,),\"fortran_order\" :True,\"descr\":\">U9\"}";
        assert_eq!(
            parse(other).unwrap(),
            Header {
                descr: plain(">U9"),
                fortran_order: true,
                shape: vec![3]
            }
        );
        let scalar = parse("{'descr': '|b1', 'fortran_order': False, 'shape': ()}").unwrap();
        assert!(scalar.shape.is_empty());
        let structured = parse(
            "{'descr': [('x', '<f4'), ('y', '<i8')], 'fortran_order': False, 'shape': (2,), }",
        )
        .unwrap();
        assert_eq!(
            structured.descr,
            Descr::Other("[('x', '<f4'), ('y', '<i8')]".into())
        );
    }

    #[test]
    fn malformed_headers_say_what_is_wrong() {
        let cases = [
            ("{'descr': '<f4', 'shape': (2,)}", "no `fortran_order`"),
            (
                "{'descr': '<f4', 'fortran_order': maybe, 'shape': (2,)}",
                "True or False",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (-2,)}",
                "dimension",
            ),
            (
                "{'descr': '<q9', 'fortran_order': False, 'shape': (2,)}",
                "dtype `<q9`",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2,)",
                "expected `}`",
            ),
            ("{'descr': '<f4', 'colour': 1}", "unknown key `colour`"),
            ("['descr']", "expected `{`"),
        ];
        for (text, why) in cases {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(why), "{text}: {e}");
        }
        let e = read(&mut &b"\x93NUMPY\x04\x00"[..])
            .unwrap_err()
            .to_string();
        assert!(e.contains("version 4.0"), "{e}");
        let e = read(&mut &b"PK\x03\x04 not npy"[..])
            .unwrap_err()
            .to_string();
        assert!(e.contains("magic"), "{e}");
        let e = read(&mut &b"\x93NUMPY\x01\x00\x40\x00{'descr'"[..])
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated header"), "{e}");
    }
}
