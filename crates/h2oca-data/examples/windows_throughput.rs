//! Reading a dataset and building every camera's windows, timed against reading the same
//! files' bytes alone: `cargo run --release -p h2oca-data --example windows_throughput -- D
//! [REPEATS]`. Each repeat times, side by side, the windows from cached files (warm), and on
//! Linux the windows from files just evicted from the page cache (cold) and a plain read of the
//! evicted files (the disk's own time for those bytes). Medians are printed.

use std::path::PathBuf;
use std::time::Instant;

use h2oca_data::Dataset;
use h2oca_data::coords::Encoding;
use h2oca_data::sequence::{OBJECT_FILE, SMPL_FILE};
use h2oca_data::windows::WindowSpec;

type Error = Box<dyn std::error::Error>;

fn main() -> Result<(), Error> {
    let root = std::env::args()
        .nth(1)
        .ok_or("usage: windows_throughput DATASET [REPEATS]")?;
    let repeats: usize = std::env::args().nth(2).map_or(Ok(5), |s| s.parse())?;
    let data = Dataset::open(&root)?;
    let body = h2oca_data::Bodies::one(h2oca_body::builtin::model());
    let names = data.sequence_names();
    let files: Vec<PathBuf> = names
        .iter()
        .filter_map(|n| data.sequence_dir(n).ok())
        .flat_map(|d| [d.join(SMPL_FILE), d.join(OBJECT_FILE)])
        .collect();
    let build = || -> Result<(f64, usize, u64), Error> {
        let started = Instant::now();
        let loaded = h2oca_data::load::windows(
            &data,
            &names,
            &body,
            &h2oca_data::calib::Cameras::All,
            &h2oca_data::load::Copies::default(),
            Encoding::default(),
            WindowSpec::default(),
        )?;
        Ok((
            started.elapsed().as_secs_f64(),
            loaded.set.len(),
            loaded.bytes_read,
        ))
    };
    let read_all = || -> Result<f64, Error> {
        let started = Instant::now();
        for f in &files {
            std::hint::black_box(std::fs::read(f)?);
        }
        Ok(started.elapsed().as_secs_f64())
    };
    let (mut warm, mut cold, mut disk) = (Vec::new(), Vec::new(), Vec::new());
    let mut size = (0, 0);
    build()?; // the first run pays for the allocator's first touches
    for _ in 0..repeats {
        let (s, windows, bytes) = build()?;
        warm.push(s);
        size = (windows, bytes);
        if evict(&files)? {
            cold.push(build()?.0);
            evict(&files)?;
            disk.push(read_all()?);
        }
    }
    let (windows, bytes) = size;
    let mb = bytes as f64 / 1e6;
    println!("{windows} windows from {mb:.1} MB in {} files", files.len());
    let line = |what: &str, times: &mut Vec<f64>| {
        if !times.is_empty() {
            times.sort_by(f64::total_cmp);
            let s = times[times.len() / 2];
            println!("{what:<32} median {s:.3} s ({:.0} MB/s)", mb / s);
        }
    };
    let median = |times: &[f64]| times.get(times.len() / 2).copied();
    line("windows, cached files", &mut warm);
    line("windows, evicted files", &mut cold);
    line("read alone, evicted files", &mut disk);
    if let (Some(c), Some(d)) = (median(&cold), median(&disk)) {
        println!(
            "windows from evicted files / reading them alone: {:.2}",
            c / d
        );
    }
    Ok(())
}

/// Drops `files` from the page cache; false where the system cannot.
fn evict(files: &[PathBuf]) -> Result<bool, Error> {
    #[cfg(target_os = "linux")]
    {
        for f in files {
            let file = std::fs::File::open(f)?;
            rustix::fs::fadvise(&file, 0, None, rustix::fs::Advice::DontNeed)?;
        }
        Ok(true)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = files;
        Ok(false)
    }
}
