//! `bb`: the command-line tool of bbsim. Each subcommand is parse -> scenario -> one bb-core
//! call -> writers; no numerics live here.

mod commands;
mod interrupt;
mod output;
mod plot;
mod progress;
mod reproduce;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Ball-and-beam simulation engine.
#[derive(Parser)]
#[command(
    name = "bb",
    version,
    about = "bbsim: simulate the ball-and-beam rig as it really behaves"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario; write the trajectory, the summary and a plot.
    Run(commands::run::Args),
    /// Fit a measured log: residual of the declared model, the effects it lacks, before/after.
    Fit(commands::fit::Args),
    /// Evaluate a fitted model (a fit report) and the declared one on another log.
    Predict(commands::predict::Args),
    /// Describing-function analysis of the band against the sampled-data loop (Nyquist plot).
    Df(commands::df::Args),
    /// Monte-Carlo or grid sweep over scenario parameters (a1/a2 maps, thresholds).
    Sweep(commands::sweep::Args),
    /// Reproduce the papers' numbers and figures: paper versus ours, with the assumptions.
    Reproduce(commands::reproduce::Args),
    /// Validate a scenario and print what it resolves to (controller gains, poles, options).
    Check(commands::check::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    interrupt::install();
    let result = match cli.command {
        Command::Run(a) => commands::run::run(a),
        Command::Check(a) => commands::check::run(a),
        Command::Fit(a) => commands::fit::run(a),
        Command::Df(a) => commands::df::run(a),
        Command::Sweep(a) => commands::sweep::run(a),
        Command::Reproduce(a) => commands::reproduce::run(a),
        Command::Predict(a) => commands::predict::run(a),
    };
    match result {
        Ok(code) => code,
        Err(_) if interrupt::requested() => {
            eprintln!("interrupted: nothing written");
            ExitCode::from(130)
        }
        Err(e) => {
            // The chain of causes, each once (an I/O error's text is already in its message).
            let mut msg = e.to_string();
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !msg.contains(&c) {
                    msg.push_str(": ");
                    msg.push_str(&c);
                }
            }
            eprintln!("error: {msg}");
            ExitCode::from(commands::exit_code(&e))
        }
    }
}
