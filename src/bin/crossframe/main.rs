//! The `crossframe` command-line tool: one module per command, each with its own options and `--help`. Run
//! `crossframe help`.

mod args;
mod common;
mod energy;
mod generate;
mod hexdom;
mod info;
mod parameterize;
mod solve;
mod tetra;

use args::{CliError, CliResult};
use std::process::ExitCode;

const USAGE: &str = "\
crossframe — boundary-aligned smooth 3D cross-frame fields (Huang, Tong, Wei, Bao 2011)

USAGE:
  crossframe solve INPUT --out FIELD.json [options]   solve a field and write it
  crossframe info INPUT                               the mesh's size, volume and bounds
  crossframe tetra SURFACE --out OUT.mesh [options]   tetrahedralize a surface, print its quality report
  crossframe parameterize FIELD.json|INPUT --out PARAM.json   a parameterization guided by the field
  crossframe hexdom FIELD.json|PARAM.json|INPUT --out OUT.mesh|OUT.vtk   a hex-dominant mesh
  crossframe energy FIELD.json [--wa W]               recompute E_f from a field file alone
  crossframe generate MODEL --out OUT.mesh|OUT.obj    write a built-in model
  crossframe help [COMMAND]                           this text, or a command's
  crossframe --version

'crossframe COMMAND --help' lists a command's options. Exit codes: 0 done, 1 failed, 2 wrong command line.
Benchmarks: 'cargo run --release --example bench -- --help' (docs/benchmarks.md).";

fn main() -> ExitCode {
    common::return_freed_vectors_to_the_system();
    // On a thread of rayon's pool, so that rayon's parallel regions start from a worker (`Solver::step` does so
    // itself; this covers the rest: reading, tetrahedralization, analysis).
    match crossframe::parallel::run_on_worker(run) {
        Ok(()) => ExitCode::SUCCESS,
        // Messages name files: shown with control and bidirectional characters escaped.
        Err(CliError::Usage(message)) => {
            eprintln!("crossframe: {}", crossframe::io::printable(&message));
            ExitCode::from(2)
        }
        Err(CliError::Failed(message)) => {
            eprintln!("crossframe: {}", crossframe::io::printable(&message));
            ExitCode::FAILURE
        }
    }
}

/// A command: its name, its usage text and what runs it on the rest of the command line.
struct Command {
    name: &'static str,
    usage: &'static str,
    run: fn(&mut lexopt::Parser) -> CliResult<()>,
}

const COMMANDS: &[Command] = &[
    Command { name: "solve", usage: solve::USAGE, run: solve::run },
    Command { name: "info", usage: info::USAGE, run: info::run },
    Command { name: "tetra", usage: tetra::USAGE, run: tetra::run },
    Command { name: "parameterize", usage: parameterize::USAGE, run: parameterize::run },
    Command { name: "hexdom", usage: hexdom::USAGE, run: hexdom::run },
    Command { name: "energy", usage: energy::USAGE, run: energy::run },
    Command { name: "generate", usage: generate::USAGE, run: generate::run },
];

fn run() -> CliResult<()> {
    use lexopt::prelude::*;
    let mut parser = lexopt::Parser::from_env();
    let name = match parser.next()? {
        Some(Value(v)) => v.string()?,
        Some(Long("help") | Short('h')) | None => {
            println!("{USAGE}");
            return Ok(());
        }
        Some(Long("version") | Short('V')) => {
            println!("crossframe {}", env!("CARGO_PKG_VERSION"));
            return Ok(());
        }
        Some(other) => return args::usage(format!("{}; see 'crossframe help'", other.unexpected())),
    };
    if name == "help" {
        return match parser.next()? {
            None => {
                println!("{USAGE}");
                Ok(())
            }
            Some(Value(v)) => {
                let topic = v.string()?;
                match COMMANDS.iter().find(|c| c.name == topic) {
                    Some(c) => {
                        println!("{}", c.usage);
                        Ok(())
                    }
                    None => args::usage(format!("no command '{topic}'; see 'crossframe help'")),
                }
            }
            Some(other) => args::usage(other.unexpected().to_string()),
        };
    }
    match COMMANDS.iter().find(|c| c.name == name) {
        Some(c) => (c.run)(&mut parser),
        None => args::usage(format!("unknown command '{name}'; see 'crossframe help'")),
    }
}
