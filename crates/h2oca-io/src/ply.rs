//! PLY mesh output (binary little-endian, double positions, `uint` face indices).

use std::io::Write;
use std::path::Path;

use crate::{Result, write_atomic};

/// Writes a triangle mesh as binary little-endian PLY, atomically.
pub fn write_mesh(path: &Path, vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> Result<()> {
    write_atomic(path, |w| {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment written by h2oca\n\
             element vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
             element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
            vertices.len(),
            faces.len()
        )?;
        for v in vertices {
            for c in v {
                w.write_all(&c.to_le_bytes())?;
            }
        }
        for f in faces {
            w.write_all(&[3u8])?;
            for i in f {
                w.write_all(&i.to_le_bytes())?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_size_are_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.ply");
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        write_mesh(&path, &v, &[[0, 1, 2]]).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let end = b"end_header\n";
        let at = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
        let header = std::str::from_utf8(&bytes[..at]).unwrap();
        assert!(header.contains("element vertex 3\n") && header.contains("element face 1\n"));
        assert_eq!(bytes.len() - at, 3 * 24 + 13);
        assert_eq!(&bytes[at + 24..at + 32], &1.0f64.to_le_bytes());
        assert_eq!(&bytes[bytes.len() - 4..], &2u32.to_le_bytes());
    }
}
