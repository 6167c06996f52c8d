//! The `evdevs` command-line tool: thin glue over the library.

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use evdevs::devstone;

/// Parallel-DEVS simulation of electric and hybrid vehicle powertrains.
#[derive(Parser)]
#[command(name = "evdevs", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the DEVStone kernel benchmark (zero transition delays).
    Devstone {
        /// Variant: li, hi, ho or homod.
        #[arg(long, value_parser = parse_kind)]
        kind: devstone::Kind,
        /// Depth d >= 1 (levels of nesting).
        #[arg(long)]
        depth: usize,
        /// Width w >= 2.
        #[arg(long)]
        width: usize,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
}

fn parse_kind(s: &str) -> Result<devstone::Kind, String> {
    s.parse()
        .map_err(|e: devstone::DevstoneError| e.to_string())
}

fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(true)
        .init();
}

fn devstone_cmd(kind: devstone::Kind, width: usize, depth: usize, json: bool) -> Result<()> {
    let r = devstone::run(kind, width, depth)
        .with_context(|| format!("DEVStone {kind} {width}x{depth}"))?;
    println!("model={} width={} depth={}", r.kind, r.width, r.depth);
    println!("atomics={}", r.atomics);
    println!("internal_transitions={}", r.internal_transitions);
    println!("external_transitions={}", r.external_transitions);
    println!("events={}", r.events);
    println!("steps={}", r.steps);
    println!("build_seconds={:.6}", r.build_seconds);
    println!("seconds={:.6}", r.seconds);
    if json {
        println!("{}", serde_json::to_string(&r)?);
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing();
    let res = match cli.command {
        Command::Devstone {
            kind,
            depth,
            width,
            json,
        } => devstone_cmd(kind, width, depth, json),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
