//! `h2oca`: human-guided 6-DoF object tracking, one subcommand per job.

mod ablate;
mod allocator;
mod args;
mod bench;
mod body;
mod demo;
mod eval;
mod infer;
mod inspect;
mod metrics;
mod print;
mod render;
mod reproduce;
mod serve;
mod stats;
mod study;
mod synth;
mod track;
mod train;
mod windows;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "h2oca",
    version,
    about = "Human-guided 6-DoF object tracking (H2O-CA)",
    long_about = "Human-guided 6-DoF object tracking (H2O-CA): predicts an object's pose in every \
                  frame from the motion of the person handling it.\n\nResults go to stdout \
                  (JSON with --json), progress and messages to stderr."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Ablate(ablate::AblateArgs),
    Bench(bench::BenchArgs),
    BenchServe(serve::BenchServeArgs),
    Body(body::BodyArgs),
    Demo(demo::DemoArgs),
    Eval(eval::EvalArgs),
    Infer(infer::InferArgs),
    Inspect(inspect::InspectArgs),
    Metrics(metrics::MetricsArgs),
    Render(render::RenderArgs),
    Reproduce(reproduce::ReproduceArgs),
    Serve(serve::ServeArgs),
    Stats(stats::StatsArgs),
    Study(study::StudyArgs),
    Synth(synth::SynthArgs),
    Track(track::TrackArgs),
    Train(train::TrainArgs),
    Windows(windows::WindowsArgs),
}

/// Runs one subcommand.
fn dispatch(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Ablate(args) => ablate::run(args),
        Command::Bench(args) => bench::run(args),
        Command::BenchServe(args) => serve::run_bench(args),
        Command::Body(args) => body::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Infer(args) => infer::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Metrics(args) => metrics::run(args),
        Command::Render(args) => render::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Serve(args) => serve::run(args),
        Command::Stats(args) => stats::run(args),
        Command::Study(args) => study::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Track(args) => track::run(args),
        Command::Train(args) => train::run(args),
        Command::Windows(args) => windows::run(args),
    }
}

fn main() -> ExitCode {
    allocator::keep_freed_memory();
    let result = dispatch(Cli::parse().command);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
