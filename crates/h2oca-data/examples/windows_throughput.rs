//! Reading a dataset and building every camera's windows, timed (for profiling the data path
//! without the network: `cargo run --release -p h2oca-data --example windows_throughput -- D`).

use std::time::Instant;

use h2oca_data::Dataset;
use h2oca_data::coords::Encoding;
use h2oca_data::windows::WindowSpec;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::env::args()
        .nth(1)
        .ok_or("usage: windows_throughput DATASET [REPEATS]")?;
    let repeats: usize = std::env::args().nth(2).map_or(Ok(5), |s| s.parse())?;
    let data = Dataset::open(&root)?;
    let body = h2oca_body::builtin::model();
    let names = data.sequence_names();
    let mut times = Vec::new();
    for _ in 0..repeats {
        let started = Instant::now();
        let loaded = h2oca_data::load::windows(
            &data,
            &names,
            &body,
            None,
            Encoding::default(),
            WindowSpec::default(),
        )?;
        let s = started.elapsed().as_secs_f64();
        times.push(s);
        eprintln!(
            "{} windows from {:.1} MB in {s:.3} s ({:.0} MB/s)",
            loaded.set.len(),
            loaded.bytes_read as f64 / 1e6,
            loaded.bytes_read as f64 / 1e6 / s
        );
    }
    times.sort_by(f64::total_cmp);
    println!("median {:.3} s", times[times.len() / 2]);
    Ok(())
}
