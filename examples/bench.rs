//! Benchmarks of the solver and the tetrahedralizer, and the generated page `docs/benchmarks.md`.
//!
//! ```text
//! cargo run --release --example bench -- solve [solver options] [--rotations N] [MESH ...]
//! cargo run --release --example bench -- tetra [tetrahedralizer options] [SURFACE ...]
//! cargo run --release --example bench -- suite [solver options] [--meshes DIR] [MESH ...]
//! cargo run --release --example bench -- param [solver options] [--meshes DIR] [MESH ...]
//! cargo run --release --example bench -- scale [solver options] [--meshes DIR]
//! cargo run --release --example bench -- page --out docs/benchmarks.md
//! ```
//! Without MESH or SURFACE arguments the reference meshes are read from `--meshes DIR` or `$CROSSFRAME_MESHES`
//! (a folder with `tets/` and `surfaces/`, such as the shared `meshes` folder). Each solve runs in its own process,
//! so that its peak memory is its own.

#[path = "../src/bin/crossframe/args.rs"]
#[allow(dead_code)]
mod args;
#[path = "../src/bin/crossframe/common.rs"]
#[allow(dead_code)]
mod common;

use args::{CliError, CliResult, SolverOptions, Token};
use crossframe::field::analysis;
use crossframe::field::optimize::{SolverKind, SolverParams};
use crossframe::tetrahedralize::{self, TetSize, TetraParams};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const USAGE: &str = "\
cargo run --release --example bench -- solve [solver options] [--rotations N] [--meshes DIR] [MESH ...]
    one solve per process; without --solver the default and the paper's solver; --rotations N: also N copies of
    each mesh under seeded random rotations, and a row of medians and ranges
cargo run --release --example bench -- tetra [tetrahedralizer options] [--meshes DIR] [SURFACE ...]
    tetrahedralize at 20k and 100k tets and print a quality table
cargo run --release --example bench -- suite [solver options] [--meshes DIR] [MESH ...]
    field quality on the suite: energy, boundary alignment and the singular graph (pieces, short pieces, edges
    touching the surface, loops) for the default and the paper's solver; without MESH the built-in models and
    every mesh of DIR (tet meshes as given, surfaces tetrahedralized at 20k tets)
cargo run --release --example bench -- param [solver options] [--meshes DIR] [MESH ...]
    the parameterization (crossframe parameterize) of the default field, free and integer: time, peak memory,
    flipped tets (all, near singular edges), gradient error, distortion, boundary faces on iso-surfaces, rounding;
    without MESH DIR/tets/{sphere_19k.mesh.gz,fandisk_20k.mesh}, cad-part, block-with-hole, rounded-box and
    DIR/tets/sphere_196k.mesh.gz (free only)
cargo run --release --example bench -- hexdom [solver options] [--meshes DIR] [MESH ...]
    hex-dominant meshes (crossframe hexdom) from the default field's integer parameterization at the default
    cell size: element counts, hex volume share, scaled Jacobian, validity, volume, times, peak memory; without
    MESH DIR/tets/{fandisk_20k,bunny_20k,rockerarm_20k}.mesh and sphere_19k.mesh.gz, cad-part, block-with-hole,
    rounded-box and DIR/surfaces/{mambo_m1,mambo_s5,cube_cyl,box_min_pcyls}.obj at 20k tets
cargo run --release --example bench -- scale [solver options] [--meshes DIR]
    the default solver on DIR/tets/{sphere_19k,sphere_196k}.mesh.gz and a 1M-tet sphere (DIR/surfaces/sphere.obj
    tetrahedralized at 980,000 tets, just under the browser's cap, kept in target/bench-meshes/sphere_1m.mesh) on
    one thread and on every core
cargo run --release --example bench -- page --out FILE.md [--meshes DIR]
    the solver, suite, parameterization, hex-dominant and tetrahedralizer tables, written as a page with the machine, the date and the command

Default meshes: DIR/tets/{sphere_19k,sphere_101k,sphere_196k}.mesh.gz and DIR/tets/fandisk_20k.mesh; surfaces
DIR/surfaces/{sphere,fandisk,bunny,rockerarm}.obj; DIR from --meshes or $CROSSFRAME_MESHES.";

const SOLVE_MESHES: [&str; 4] =
    ["sphere_19k.mesh.gz", "sphere_101k.mesh.gz", "sphere_196k.mesh.gz", "fandisk_20k.mesh"];
const TETRA_SURFACES: [&str; 4] = ["sphere.obj", "fandisk.obj", "bunny.obj", "rockerarm.obj"];
/// The models of the parameterization table: reference tet meshes (under `DIR/tets`), then built-in models.
const PARAM_MESHES: [&str; 2] = ["sphere_19k.mesh.gz", "fandisk_20k.mesh"];
const PARAM_BUILTINS: [&str; 3] = ["cad-part", "block-with-hole", "rounded-box"];
/// The large mesh of the parameterization table (free mode only).
const PARAM_LARGE: &str = "sphere_196k.mesh.gz";
/// The models of the hex-dominant table: reference tet meshes, built-in models, reference CAD surfaces.
const HEXDOM_MESHES: [&str; 4] = ["fandisk_20k.mesh", "sphere_19k.mesh.gz", "bunny_20k.mesh", "rockerarm_20k.mesh"];
const HEXDOM_BUILTINS: [&str; 3] = ["cad-part", "block-with-hole", "rounded-box"];
const HEXDOM_SURFACES: [&str; 4] = ["mambo_m1.obj", "mambo_s5.obj", "cube_cyl.obj", "box_min_pcyls.obj"];
/// The reference tet meshes of the scale table (under `DIR/tets`), before the 1M-tet sphere.
const SCALE_MESHES: [&str; 2] = ["sphere_19k.mesh.gz", "sphere_196k.mesh.gz"];
/// The scale table's largest mesh: `DIR/surfaces/sphere.obj` at this many tets, which the tetrahedralizer meets within
/// 2%: just under the browser's cap of a million (`geometry::mesh::MAX_TETS` on wasm32), so that the browser benchmark
/// solves the same mesh.
const SCALE_MILLION_TETS: usize = 980_000;
/// The built-in models of the quality suite.
const SUITE_BUILTINS: [&str; 7] = ["ball", "box", "torus", "cad-part", "rounded-box", "block-with-hole", "sphere"];

fn main() -> ExitCode {
    common::return_freed_vectors_to_the_system();
    match crossframe::parallel::run_on_worker(run) {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Usage(message)) => {
            eprintln!("bench: {message}\n\n{USAGE}");
            ExitCode::from(2)
        }
        Err(CliError::Failed(message)) => {
            eprintln!("bench: {message}");
            ExitCode::FAILURE
        }
    }
}

/// What the command line asked for.
struct Request {
    command: String,
    positional: Vec<String>,
    solver: SolverOptions,
    tetra: TetraParams,
    rotations: u64,
    rotate_seed: u64,
    meshes: Option<PathBuf>,
    out: Option<PathBuf>,
    /// `one-param`: the free mode only.
    free_only: bool,
}

fn parse() -> CliResult<Request> {
    let mut parser = lexopt::Parser::from_env();
    let mut r = Request {
        command: String::new(),
        positional: Vec::new(),
        solver: SolverOptions::default(),
        tetra: TetraParams::default(),
        rotations: 0,
        rotate_seed: 0,
        meshes: None,
        out: None,
        free_only: false,
    };
    while let Some(token) = args::next_token(&mut parser)? {
        match token {
            Token::Value(v) if r.command.is_empty() => r.command = v,
            Token::Value(v) => r.positional.push(v),
            Token::Long(name) => match name.as_str() {
                "help" => r.command = "help".into(),
                "rotations" => r.rotations = args::whole_number(&mut parser, "--rotations")?,
                "free-only" => r.free_only = true,
                "rotate" => r.rotate_seed = args::whole_number(&mut parser, "--rotate")?,
                "meshes" => r.meshes = Some(args::path(&mut parser)?),
                "out" => r.out = Some(args::path(&mut parser)?),
                n => {
                    if !(r.solver.parse(n, &mut parser)? || args::parse_tetra_option(&mut r.tetra, n, &mut parser)?) {
                        return args::usage(format!("invalid option '--{n}'"));
                    }
                }
            },
            Token::Short(c) => return args::usage(format!("invalid option '-{c}'")),
        }
    }
    Ok(r)
}

/// The reference meshes' folder: `--meshes DIR` or `$CROSSFRAME_MESHES`.
fn meshes_dir(r: &Request) -> CliResult<PathBuf> {
    let dir =
        r.meshes.clone().or_else(|| std::env::var_os("CROSSFRAME_MESHES").map(PathBuf::from)).ok_or_else(|| {
            CliError::Usage(
                "no meshes given: name MESH files, or the reference folder with --meshes DIR or $CROSSFRAME_MESHES"
                    .into(),
            )
        })?;
    if !dir.is_dir() {
        return Err(CliError::Failed(format!("{}: not a folder", dir.display())));
    }
    Ok(dir)
}

/// `names` under `dir/sub`, those that exist (a missing one is named on stderr).
fn existing(dir: &Path, sub: &str, names: &[&str]) -> Vec<String> {
    names
        .iter()
        .map(|n| dir.join(sub).join(n))
        .filter(|p| {
            let there = p.exists();
            if !there {
                eprintln!("bench: {} is not there; skipped", p.display());
            }
            there
        })
        .map(|p| p.to_string_lossy().into_owned())
        .collect()
}

/// The solver variants of a `solve` run: the one `--solver` named, or the default and the paper's.
fn variants(options: &SolverOptions) -> CliResult<Vec<SolverParams>> {
    Ok(match options.kind {
        Some(_) => vec![options.params()?],
        None => vec![options.params()?, options.params_for(SolverKind::Paper)?],
    })
}

fn run() -> CliResult<()> {
    let r = parse()?;
    match r.command.as_str() {
        "solve" => {
            let meshes = if r.positional.is_empty() {
                existing(&meshes_dir(&r)?, "tets", &SOLVE_MESHES)
            } else {
                r.positional.clone()
            };
            solve_table(&meshes, &variants(&r.solver)?, r.rotations)?;
        }
        "tetra" => {
            let surfaces = if r.positional.is_empty() {
                existing(&meshes_dir(&r)?, "surfaces", &TETRA_SURFACES)
            } else {
                r.positional.clone()
            };
            tetra_table(&surfaces, &r.tetra)?;
        }
        "suite" => {
            let models = if r.positional.is_empty() { suite_models(&meshes_dir(&r)?)? } else { r.positional.clone() };
            suite_table(&models, &variants(&r.solver)?)?;
        }
        "param" => {
            let models = if r.positional.is_empty() {
                param_models(&meshes_dir(&r)?)
            } else {
                r.positional.iter().map(|m| (m.clone(), true)).collect()
            };
            param_table(&models, r.solver.params()?)?;
        }
        "one-param" => {
            let input = args::single(r.positional.clone(), "one-param", "one MESH")?;
            println!("{}", param_one(&input, r.solver.params()?, &r.tetra, r.free_only)?);
        }
        "hexdom" => {
            let models = if r.positional.is_empty() { hexdom_models(&meshes_dir(&r)?) } else { r.positional.clone() };
            println!("{}", hexdom_table(&models, r.solver.params()?)?);
        }
        "one-hexdom" => {
            let input = args::single(r.positional.clone(), "one-hexdom", "one MESH")?;
            println!("{}", hexdom_one(&input, r.solver.params()?, &r.tetra)?);
        }
        "one-structure" => {
            let input = args::single(r.positional.clone(), "one-structure", "one MESH")?;
            println!("{}", structure_one(&input, r.solver.params()?, &r.tetra)?);
        }
        "one" => {
            let input = args::single(r.positional.clone(), "one", "one MESH")?;
            println!("{}", solve_one(&input, r.solver.params()?, &r.tetra, r.rotate_seed)?);
        }
        "scale" => {
            scale_table(&scale_models(&meshes_dir(&r)?)?, r.solver.params()?)?;
        }
        "page" => {
            let out = r.out.clone().ok_or_else(|| CliError::Usage("page needs --out FILE.md".into()))?;
            let dir = meshes_dir(&r)?;
            let solve = solve_table(&existing(&dir, "tets", &SOLVE_MESHES), &variants(&r.solver)?, r.rotations)?;
            let scale = scale_table(&scale_models(&dir)?, r.solver.params()?)?;
            let suite = suite_table(&suite_models(&dir)?, &variants(&r.solver)?)?;
            let param = param_table(&param_models(&dir), r.solver.params()?)?;
            let hexdom = hexdom_table(&hexdom_models(&dir), r.solver.params()?)?;
            let tetra = tetra_table(&existing(&dir, "surfaces", &TETRA_SURFACES), &r.tetra)?;
            let page = benchmarks_page(&solve, &scale, &suite, &param, &hexdom, &tetra);
            std::fs::write(&out, page).map_err(|e| format!("{}: {e}", out.display()))?;
            println!("wrote {}", out.display());
        }
        "help" | "" => println!("{USAGE}"),
        other => return args::usage(format!("unknown benchmark '{other}'")),
    }
    Ok(())
}

/// The generated benchmarks page: how it was made, on what, when, and the two tables.
fn benchmarks_page(solve: &str, scale: &str, suite: &str, param: &str, hexdom: &str, tetra: &str) -> String {
    let command: Vec<String> = std::env::args().skip(1).collect();
    format!(
        "# Benchmarks\n\n\
         Generated by `cargo run --release --example bench -- {}` (do not edit: run it again).\n\n\
         - Machine: {}\n- Date: {} (UTC)\n\n\
         ## Solver\n\n\
         One solve per process, the mesh as read. *default* is `SolverParams::default()`, *paper* the paper's method \
         (`--solver paper`). Times in seconds: reading the mesh, the initialization (linear solve and projection), \
         L-BFGS, and in all; peak resident memory of the process; singular edges as `crossframe solve` counts them.\n\n\
         {solve}\n\
         ## Scale\n\n\
         `bench scale`: the default solver on the spheres of 19k and 196k tets and on a sphere of a million tets \
         (the shared `sphere.obj` tetrahedralized at 980,000 tets, which the tetrahedralizer meets within 2%: just \
         under the browser's cap of a million, so that both solve the same mesh), one process per row, on \
         one thread and on every core (`RAYON_NUM_THREADS`); the columns as in the solver table. The fields are the \
         same bits on any number of threads. The browser's figures are in \
         [benchmarks-web-solver.md](benchmarks-web-solver.md).\n\n\
         {scale}\n\
         ## Field quality on the suite\n\n\
         `bench suite`: the built-in models and every reference mesh (tet meshes as given, surfaces tetrahedralized at \
         20k tets). E_f (eq. 14); boundary alignment: median and 95th percentile of the angle between each boundary \
         face's normal and the nearest frame axis; the singular graph as `crossframe solve` reports it \
         (docs/method.md): singular edges, those touching the surface, pieces, short pieces (at most three edges) and \
         those touching the surface, closed loops, junctions, surface points, length over the bounding-box diagonal. \
         The *all* rows sum the columns over the suite.\n\n\
         {suite}\n\
         ## Parameterization\n\n\
         `bench param`: the default field of each model (solved first, not timed here), then `crossframe parameterize` \
         in free and integer mode at the default size (2 × the mean edge length) and boundary bend (20°), one process \
         per model. Seconds of the parameterization alone (cut, constraints, solves); peak resident memory of the \
         process (the field's solve included); tets with `det ∇u ≤ 0`, all and those with a vertex on a singular edge \
         of the tet frames, and their share of the volume; the relative RMS of `h∇u − Rᵀ`; `σ_max/σ_min` of `∇u`, \
         median and 95th percentile; boundary faces on an iso-surface (integer in integer mode); the integer \
         quantities rounded, implied by others and in conflict, and the re-solves (docs/method.md).\n\n\
         {param}\n\
         ## Hex-dominant meshes\n\n\
         `bench hexdom`: the default field of each model (surfaces tetrahedralized at 20k tets), its integer \
         parameterization at the mesher's default cell size (half the mean edge length) and `crossframe hexdom`'s \
         mesh, one process per model. Seconds of the parameterization and of the mesher; peak resident memory of the \
         process; elements by type; the share of the volume in hexahedra; the hexahedra's scaled Jacobian, least and \
         median; the mesh's volume against the tet mesh's; the independent check (`MixedMesh::check`: inverted \
         elements, non-conforming quads, open edges of the boundary surface); cells offered as hexahedra, turned \
         into cones for conformity, filled by cones and by pieces (docs/method.md, \"Hex-dominant meshes\"); where \
         the volume not in hexahedra lies (`volume_loss`, docs/formats.md): cells holding an inverted tet, other cells \
         not whole boxes at the boundary and inside, boxes of too low a scaled Jacobian, candidates turned into \
         cones.\n\n\
         {hexdom}\n\
         ## Tetrahedralizer\n\n\
         Each surface at two tet targets (`crossframe tetra SURFACE --tets N`); the columns are the quality report \
         (docs/tetrahedralizer.md).\n\n\
         {tetra}",
        command.join(" "),
        machine(),
        utc_date(),
    )
}

/// CPU model, logical cores and memory, from `/proc` where there is one.
fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|r| r.split_once(':')).map(|(_, m)| m.trim().to_string()))
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let memory = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|r| r.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(String::new(), |kb| format!(", {:.0} GiB", kb / (1024.0 * 1024.0)));
    format!("{model}, {cores} logical cores{memory}, {}", std::env::consts::OS)
}

/// Today's date from the system clock (proleptic Gregorian, UTC).
fn utc_date() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let days = (secs / 86_400) as i64;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}")
}

/// The command-line options that reproduce `p` (for a child process).
fn args_of(p: &SolverParams) -> Vec<String> {
    let lower = |s: String| s.to_lowercase();
    let mut args: Vec<String> = [
        ("--solver", lower(format!("{:?}", p.kind))),
        ("--boundary", lower(format!("{:?}", p.boundary))),
        ("--wa", p.alignment_weight.to_string()),
        (
            "--init-wa",
            match p.second_init_alignment_weight {
                Some(second) => format!("{},{second}", p.init_alignment_weight),
                None => p.init_alignment_weight.to_string(),
            },
        ),
        ("--init-space", lower(format!("{:?}", p.init_space))),
        ("--tol", p.tolerance.to_string()),
        ("--init-tol", p.init_tolerance.to_string()),
        ("--max-iters", p.max_iterations.to_string()),
        ("--memory", p.lbfgs_memory.to_string()),
    ]
    .into_iter()
    // The constrained initialization takes neither a weight nor a space.
    .filter(|(k, _)| !(p.init_constrained && (*k == "--init-wa" || *k == "--init-space")))
    .flat_map(|(k, v)| [k.to_string(), v])
    .collect();
    if p.init_constrained {
        args.push("--init-constrained".into());
    }
    if !p.precondition {
        args.push("--no-precondition".into());
    }
    args
}

fn solve_table(meshes: &[String], variants: &[SolverParams], rotations: u64) -> Result<String, String> {
    let mut table = Table::new(
        "| mesh | solver | tets | face nodes | read s | init s | L-BFGS s | total s | iterations | evaluations | ms/eval | peak MB | E_f | singular edges |",
    );
    for m in meshes {
        for params in variants {
            let mut rows: Vec<Vec<String>> = Vec::new();
            for seed in 0..=rotations {
                let text = child(&["one", m.as_str(), "--rotate", &seed.to_string()], params)?;
                for line in text.lines() {
                    table.row(line.to_string());
                }
                rows.extend(
                    text.lines().map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()),
                );
            }
            if rotations > 0 {
                table.row(spread_row(&rows, &solver_label(params))?);
            }
        }
    }
    Ok(table.text)
}

/// The scale table's meshes: the reference spheres, then the 1M-tet sphere, made from `DIR/surfaces/sphere.obj` the
/// first time and kept in `target/bench-meshes/` (written to a temporary file, then renamed).
fn scale_models(dir: &Path) -> Result<Vec<String>, String> {
    let mut models = existing(dir, "tets", &SCALE_MESHES);
    let surface = dir.join("surfaces").join("sphere.obj");
    if !surface.exists() {
        eprintln!("bench: {} is not there; the 1M-tet sphere is skipped", surface.display());
        return Ok(models);
    }
    let cache = Path::new("target").join("bench-meshes");
    let out = cache.join("sphere_1m.mesh");
    if !out.exists() {
        eprintln!("bench: tetrahedralizing {} at {SCALE_MILLION_TETS} tets into {}", surface.display(), out.display());
        let bytes = std::fs::read(&surface).map_err(|e| format!("{}: {e}", surface.display()))?;
        let params = TetraParams { size: TetSize::Count(SCALE_MILLION_TETS), ..TetraParams::default() };
        let name = surface.to_string_lossy();
        let t = tetrahedralize::tetrahedralize_file(&name, &bytes, &params).map_err(|e| format!("{name}: {e}"))?;
        let (mesh, _) = t.mesh.build().map_err(|e| format!("{name}: {e}"))?;
        std::fs::create_dir_all(&cache).map_err(|e| format!("{}: {e}", cache.display()))?;
        let partial = out.with_extension("mesh.partial");
        std::fs::write(&partial, crossframe::io::write_medit(&mesh))
            .map_err(|e| format!("{}: {e}", partial.display()))?;
        std::fs::rename(&partial, &out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    models.push(out.to_string_lossy().into_owned());
    Ok(models)
}

/// Each mesh solved on one thread and on every core, one process each: the solver table's columns with a column of
/// threads.
fn scale_table(meshes: &[String], params: SolverParams) -> Result<String, String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut counts = vec![1, cores];
    counts.dedup();
    let mut table = Table::new(
        "| mesh | solver | threads | tets | face nodes | read s | init s | L-BFGS s | total s | iterations | evaluations | ms/eval | peak MB | E_f | singular edges |",
    );
    for m in meshes {
        for &threads in &counts {
            let text = child_env(&["one", m.as_str()], &params, &[("RAYON_NUM_THREADS", threads.to_string())])?;
            for line in text.lines() {
                // `| mesh | solver | rest…`: the threads after the solver.
                let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
                if cells.len() > 2 {
                    table.row(format!("| {} | {} | {threads} | {} |", cells[0], cells[1], cells[2..].join(" | ")));
                }
            }
        }
    }
    Ok(table.text)
}

/// A markdown table printed as it grows.
struct Table {
    text: String,
}

impl Table {
    /// A table with this header row (and its separator).
    fn new(header: &str) -> Table {
        let mut t = Table { text: String::new() };
        t.row(header.to_string());
        t.row(format!("|{}", "---|".repeat(header.matches('|').count().saturating_sub(1))));
        t
    }

    fn row(&mut self, line: String) {
        println!("{line}");
        self.text.push_str(&line);
        self.text.push('\n');
    }
}

/// Runs this benchmark binary with `args` and `params`' options in a process of its own (so that its peak memory
/// is its own) and returns what it printed.
fn child(args: &[&str], params: &SolverParams) -> Result<String, String> {
    child_env(args, params, &[])
}

/// [`child`] with these environment variables set.
fn child_env(args: &[&str], params: &SolverParams, env: &[(&str, String)]) -> Result<String, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let output = std::process::Command::new(&exe)
        .args(args)
        .args(args_of(params))
        .envs(env.iter().map(|(k, v)| (k, v)))
        .output()
        .map_err(|e| e.to_string())?;
    if !output.status.success() {
        return Err(format!("{}: {}", args.get(1).unwrap_or(&""), String::from_utf8_lossy(&output.stderr)));
    }
    Ok(String::from_utf8_lossy(&output.stdout).into_owned())
}

/// The summary of one mesh's rows over its orientations: medians, with the range of total time, iterations, E_f
/// and singular edges, and the largest peak.
fn spread_row(rows: &[Vec<String>], label: &str) -> Result<String, String> {
    let column = |c: usize| -> Result<Vec<f64>, String> {
        let mut v = rows
            .iter()
            .map(|r| r.get(c).and_then(|x| x.parse::<f64>().ok()).ok_or_else(|| format!("bench row {r:?}")))
            .collect::<Result<Vec<f64>, String>>()?;
        v.sort_by(f64::total_cmp);
        Ok(v)
    };
    let median = |v: &[f64]| 0.5 * (v[(v.len() - 1) / 2] + v[v.len() / 2]);
    let med = |c: usize, digits: usize| column(c).map(|v| format!("{:.digits$}", median(&v)));
    let spread = |c: usize, digits: usize| {
        column(c).map(|v| format!("{:.digits$} ({:.digits$}–{:.digits$})", median(&v), v[0], v[v.len() - 1]))
    };
    let first = rows.first().ok_or("no bench rows")?;
    let count_digits = |c: usize| column(c).map(|v| if v.len() % 2 == 0 { 1 } else { 0 });
    Ok(format!(
        "| {} | {label}: median (range) of {} orientations | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} | {} | {} |",
        first[0],
        rows.len(),
        first[2],
        first[3],
        med(4, 2)?,
        med(5, 2)?,
        med(6, 2)?,
        spread(7, 2)?,
        spread(8, count_digits(8)?)?,
        med(9, count_digits(9)?)?,
        med(10, 1)?,
        column(11)?.last().copied().unwrap_or(f64::NAN),
        spread(12, 2)?,
        spread(13, count_digits(13)?)?,
    ))
}

fn solve_one(input: &str, params: SolverParams, tetra: &TetraParams, seed: u64) -> Result<String, String> {
    let t0 = std::time::Instant::now();
    let (mesh, _) = common::load_rotated(input, tetra, seed)?;
    let read = t0.elapsed().as_secs_f64();
    let (tets, nodes) = (mesh.tets.len(), mesh.face_count());
    let solved = common::run_solver(mesh, params, false)?;
    let r = solved.report;
    let opt = solved.seconds - solved.init_seconds;
    // The solve's peak (read, initialization, optimization), before the analysis below.
    let peak = common::peak_memory_bytes().map_or(f64::NAN, |b| b as f64 / 1e6);
    let singular = solved.solver.singular_edges();
    let name = Path::new(input).file_name().map_or(input.to_string(), |n| n.to_string_lossy().to_string());
    Ok(format!(
        "| {name} | {}{} | {tets} | {nodes} | {read:.2} | {:.2} | {opt:.2} | {:.2} | {} | {} | {:.1} | {peak:.0} | {:.2} | {} |",
        solver_label(&params),
        if seed == 0 { String::new() } else { format!(", rotation {seed}") },
        solved.init_seconds,
        read + solved.seconds,
        r.iteration,
        r.evaluations,
        1e3 * opt / r.evaluations.max(1) as f64,
        r.energy.total,
        singular.len()
    ))
}

/// `default`, `paper`, or what differs: solver (`, γI` without the preconditioner), boundary, initialization space
/// and weight; then the other options that differ from that preset (memory, tolerances, `w_a`, constrained
/// initialization; not the iteration cap).
fn solver_label(p: &SolverParams) -> String {
    let preconditioned = |q: &SolverParams| q.kind == SolverKind::Rotation && q.precondition;
    let key = |q: &SolverParams| {
        (q.kind, q.boundary, q.init_space, q.init_alignment_weight, q.second_init_alignment_weight, preconditioned(q))
    };
    let (mut label, preset) = if key(p) == key(&SolverParams::default()) {
        ("default".to_string(), SolverParams::default())
    } else if key(p) == key(&SolverParams::paper()) {
        ("paper".to_string(), SolverParams::paper())
    } else {
        let label = format!(
            "{}{}, {}, {} init {}",
            format!("{:?}", p.kind).to_lowercase(),
            if p.kind == SolverKind::Rotation && !preconditioned(p) { " γI" } else { "" },
            format!("{:?}", p.boundary).to_lowercase(),
            format!("{:?}", p.init_space).to_lowercase(),
            match p.second_init_alignment_weight {
                Some(second) => format!("{} and {second}", p.init_alignment_weight),
                None => p.init_alignment_weight.to_string(),
            }
        );
        (label, SolverParams::default())
    };
    if p.lbfgs_memory != preset.lbfgs_memory {
        label += &format!(", memory {}", p.lbfgs_memory);
    }
    if p.tolerance != preset.tolerance {
        label += &format!(", tol {:e}", p.tolerance);
    }
    if p.init_tolerance != preset.init_tolerance {
        label += &format!(", init tol {:e}", p.init_tolerance);
    }
    if p.alignment_weight != preset.alignment_weight {
        label += &format!(", w_a {}", p.alignment_weight);
    }
    if p.init_constrained != preset.init_constrained {
        label += ", constrained init";
    }
    label
}

/// The quality suite: the built-in models, then every tet mesh (`DIR/tets/*.mesh[.gz]`) and surface
/// (`DIR/surfaces/*.obj`) of the reference folder, in name order.
fn suite_models(dir: &Path) -> CliResult<Vec<String>> {
    let mut models: Vec<String> = SUITE_BUILTINS.iter().map(|s| s.to_string()).collect();
    for (sub, keep) in [("tets", [".mesh", ".mesh.gz"].as_slice()), ("surfaces", [".obj"].as_slice())] {
        let folder = dir.join(sub);
        let entries = std::fs::read_dir(&folder).map_err(|e| format!("{}: {e}", folder.display()))?;
        let mut found: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.path().to_string_lossy().into_owned())
            .filter(|p| keep.iter().any(|k| p.ends_with(k)))
            .collect();
        found.sort();
        models.extend(found);
    }
    Ok(models)
}

/// One row per model and solver (each solve in its own process), and per solver a row of sums.
fn suite_table(models: &[String], variants: &[SolverParams]) -> Result<String, String> {
    let mut table = Table::new(
        "| model | solver | tets | E_f | align median ° | align p95 ° | singular edges | touching | pieces | short | short touching | closed loops | junctions | surface points | length / diagonal | s |",
    );
    for params in variants {
        let mut sums = [0.0f64; 9];
        for m in models {
            let line = child(&["one-structure", m.as_str()], params)?.trim().to_string();
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            // Singular edges … surface points: columns 6–13.
            for (k, sum) in sums.iter_mut().enumerate().take(8) {
                *sum += cells.get(6 + k).and_then(|c| c.parse::<f64>().ok()).unwrap_or(0.0);
            }
            sums[8] += 1.0;
            table.row(line);
        }
        table.row(format!(
            "| all {} models | {} | | | | | {} | | |",
            sums[8],
            solver_label(params),
            sums[..8].iter().map(|v| format!("{v:.0}")).collect::<Vec<_>>().join(" | ")
        ));
    }
    Ok(table.text)
}

/// The default models of [`param_table`]: `(model, both modes)`.
fn param_models(dir: &Path) -> Vec<(String, bool)> {
    let mut models: Vec<(String, bool)> = existing(dir, "tets", &PARAM_MESHES).into_iter().map(|m| (m, true)).collect();
    models.extend(PARAM_BUILTINS.iter().map(|m| (m.to_string(), true)));
    models.extend(existing(dir, "tets", &[PARAM_LARGE]).into_iter().map(|m| (m, false)));
    models
}

/// The default models of [`hexdom_table`].
fn hexdom_models(dir: &Path) -> Vec<String> {
    let mut models = existing(dir, "tets", &HEXDOM_MESHES);
    models.extend(HEXDOM_BUILTINS.iter().map(|m| m.to_string()));
    models.extend(existing(dir, "surfaces", &HEXDOM_SURFACES));
    models
}

/// One row per model, each model in a process of its own.
fn hexdom_table(models: &[String], params: SolverParams) -> Result<String, String> {
    let mut table = Table::new(
        "| model | tets | size | param s | mesh s | peak MB | hexahedra | pyramids | tetrahedra | hex volume | SJ min / median | volume vs tets | inverted / non-conforming / open | cells: offered / to cones / cones / pieces | not hex %: inverted tet / boundary / inside / low SJ / demoted |",
    );
    for m in models {
        let out = child(&["one-hexdom", m.as_str()], &params)?;
        for line in out.lines().filter(|l| l.starts_with('|')) {
            table.row(line.to_string());
        }
    }
    Ok(table.text)
}

/// One model's hex-dominant row (see [`hexdom_table`]).
fn hexdom_one(input: &str, params: SolverParams, tetra: &TetraParams) -> Result<String, String> {
    use crossframe::hexdom::{default_size, hex_dominant, HexDominantParams};
    use crossframe::parameterization::{Mode, ParameterizationParams, Parameterizer};
    let tetra = TetraParams { size: TetSize::Count(20_000), ..*tetra };
    let (mesh, _) = common::load(input, &tetra)?;
    let solved = common::run_solver(mesh, params, false)?;
    let frames = solved.solver.frame_rotations();
    let mesh = solved.solver.mesh().clone();
    drop(solved);
    let name = Path::new(input).file_name().map_or(input.to_string(), |n| n.to_string_lossy().to_string());
    let size = default_size(&mesh);
    let t0 = std::time::Instant::now();
    let p = ParameterizationParams { size: Some(size), mode: Mode::Integer, ..Default::default() };
    let mut param = Parameterizer::new(mesh.clone(), &frames, p).map_err(|e| format!("{input}: {e}"))?;
    let uvw = param.run_to_completion().uvw.clone();
    drop(param);
    let param_seconds = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let made = hex_dominant(&mesh, &uvw, &HexDominantParams::default()).map_err(|e| format!("{input}: {e}"))?;
    let mesh_seconds = t1.elapsed().as_secs_f64();
    let r = made.report;
    let peak = common::peak_memory_bytes().map_or("–".to_string(), |b| format!("{:.0}", b as f64 / 1e6));
    Ok(format!(
        "| {name} | {} | {size:.4} | {param_seconds:.2} | {mesh_seconds:.2} | {peak} | {} | {} | {} | {:.1}% | {:.2} / {:.2} | {:+.2}% | {} / {} / {} | {} / {} / {} / {} | {:.1} / {:.1} / {:.1} / {:.1} / {:.1} |",
        mesh.tets.len(),
        r.hexahedra,
        r.pyramids,
        r.tetrahedra,
        100.0 * r.hex_volume_share,
        r.hex_min_scaled_jacobian,
        r.hex_median_scaled_jacobian,
        100.0 * (r.volume / r.input_volume - 1.0),
        r.inverted,
        r.nonconforming_quads,
        r.open_boundary_edges,
        r.assembly.candidates,
        r.assembly.demoted,
        r.assembly.cone_cells,
        r.assembly.piece_cells,
        100.0 * r.volume_loss.flipped,
        100.0 * r.volume_loss.boundary_not_box,
        100.0 * r.volume_loss.interior_not_box,
        100.0 * r.volume_loss.low_jacobian,
        100.0 * (r.volume_loss.demoted_beside_pieces + r.volume_loss.demoted_face_not_quad + r.volume_loss.demoted_crack + r.volume_loss.demoted_joined),
    ))
}

/// One row per model and mode, each model in a process of its own.
fn param_table(models: &[(String, bool)], params: SolverParams) -> Result<String, String> {
    let mut table = Table::new(
        "| model | mode | tets | s | peak MB | flipped (near singular) | flipped volume | gradient error | distortion median / p95 | boundary faces on iso-surfaces | rounded / implied / conflicts / re-solves |",
    );
    for (m, both) in models {
        let mut args = vec!["one-param", m.as_str()];
        if !both {
            args.push("--free-only");
        }
        let out = child(&args, &params)?;
        for line in out.lines().filter(|l| l.starts_with('|')) {
            table.row(line.to_string());
        }
    }
    Ok(table.text)
}

/// One model's parameterization rows (see [`param_table`]).
fn param_one(input: &str, params: SolverParams, tetra: &TetraParams, free_only: bool) -> Result<String, String> {
    use crossframe::parameterization::{Mode, ParameterizationParams, Parameterizer};
    let tetra = TetraParams { size: TetSize::Count(20_000), ..*tetra };
    let (mesh, _) = common::load(input, &tetra)?;
    let solved = common::run_solver(mesh, params, false)?;
    let frames = solved.solver.frame_rotations();
    let mesh = solved.solver.mesh().clone();
    drop(solved);
    let name = Path::new(input).file_name().map_or(input.to_string(), |n| n.to_string_lossy().to_string());
    let mut rows = Vec::new();
    for mode in [Mode::Free, Mode::Integer] {
        if mode == Mode::Integer && free_only {
            continue;
        }
        let t0 = std::time::Instant::now();
        let mut p = Parameterizer::new(mesh.clone(), &frames, ParameterizationParams { mode, ..Default::default() })
            .map_err(|e| format!("{input}: {e}"))?;
        let r = p.run_to_completion().clone();
        let seconds = t0.elapsed().as_secs_f64();
        let q = r.quality;
        let peak = common::peak_memory_bytes().map_or("–".to_string(), |b| format!("{:.0}", b as f64 / 1e6));
        rows.push(format!(
            "| {name} | {} | {} | {seconds:.2} | {peak} | {} ({}) | {:.3}% | {:.1}% | {:.2} / {:.2} | {} of {} | {} |",
            if mode == Mode::Free { "free" } else { "integer" },
            mesh.tets.len(),
            q.flipped_tets,
            q.flipped_near_singular,
            100.0 * q.flipped_volume_share,
            100.0 * q.gradient_error,
            q.distortion_median,
            q.distortion_p95,
            q.boundary_faces_on_iso_surfaces,
            mesh.boundary_faces.len(),
            r.integer.map_or("–".to_string(), |i| format!(
                "{} / {} / {} / {}",
                i.rounded, i.implied, i.conflicts, i.rounds
            )),
        ));
    }
    Ok(rows.join("\n"))
}

/// One model's field-quality row (see [`suite_table`]).
fn structure_one(input: &str, params: SolverParams, tetra: &TetraParams) -> Result<String, String> {
    let t0 = std::time::Instant::now();
    let tetra = TetraParams { size: TetSize::Count(20_000), ..*tetra };
    let (mesh, _) = common::load(input, &tetra)?;
    let solved = common::run_solver(mesh, params, false)?;
    let mesh = solved.solver.mesh();
    let rotations = solved.solver.frame_rotations();
    let g = analysis::summarize_singular_graph(mesh, &solved.solver.singular_edges());
    let (median, p95) = common::alignment_percentiles(mesh, &rotations);
    let (lo, hi) = mesh.bounds();
    let name = Path::new(input).file_name().map_or(input.to_string(), |n| n.to_string_lossy().to_string());
    Ok(format!(
        "| {name} | {} | {} | {:.2} | {median:.2} | {p95:.2} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.1} |",
        solver_label(&params),
        mesh.tets.len(),
        solved.report.energy.total,
        g.edges,
        g.touching_edges,
        g.components,
        g.short_components,
        g.short_touching_components,
        g.closed_loops,
        g.junctions,
        g.boundary_vertices,
        g.length / (hi - lo).length().max(f64::MIN_POSITIVE),
        t0.elapsed().as_secs_f64()
    ))
}

fn tetra_table(surfaces: &[String], tetra: &TetraParams) -> Result<String, String> {
    let mut table = Table::new(
        "| surface | target | tets | s | inverted | min / max dihedral | min dihedral off features | < 10° | \
         volume error | boundary p99 / max | features kept | genus in / out | manifold |",
    );
    for input in surfaces {
        let bytes = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
        for n in [20_000usize, 100_000] {
            let params = TetraParams { size: TetSize::Count(n), ..*tetra };
            let start = std::time::Instant::now();
            let t = tetrahedralize::tetrahedralize_file(input, &bytes, &params).map_err(|e| format!("{input}: {e}"))?;
            let seconds = start.elapsed().as_secs_f64();
            let q = &t.quality;
            let g = |g: Option<i64>| g.map_or("–".to_string(), |g| g.to_string());
            let name = Path::new(input).file_name().map_or(input.to_string(), |n| n.to_string_lossy().to_string());
            table.row(format!(
                "| {name} | {n} | {} | {seconds:.2} | {} | {:.1}° / {:.1}° | {:.1}° | {:.3}% | {:.2}% | {:.2}% / {:.2}% | \
                 {:.1}% | {} / {} | {} |",
                q.tets,
                q.inverted_tets,
                q.min_dihedral_degrees,
                q.max_dihedral_degrees,
                q.min_dihedral_away_from_features_degrees,
                100.0 * q.share_under_10_degrees,
                100.0 * q.volume_error,
                100.0 * q.boundary_distance_p99,
                100.0 * q.boundary_distance_max,
                100.0 * q.feature_length_kept,
                g(q.input_genus),
                g(q.boundary_genus),
                if q.boundary_manifold { "yes" } else { "no" }
            ));
        }
    }
    Ok(table.text)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default and the paper's parameters are labelled by name, anything else by what differs.
    #[test]
    fn labels_name_the_presets_and_what_differs() {
        assert_eq!(solver_label(&SolverParams::default()), "default");
        assert_eq!(solver_label(&SolverParams::paper()), "paper");
        let penalty =
            SolverParams { boundary: crossframe::field::optimize::BoundaryMode::Penalty, ..Default::default() };
        assert!(solver_label(&penalty).contains("penalty"), "{}", solver_label(&penalty));
        let memory = SolverParams { lbfgs_memory: 3, ..Default::default() };
        assert_eq!(solver_label(&memory), "default, memory 3");
    }

    /// A child's arguments reproduce its parameters.
    #[test]
    fn child_arguments_round_trip() {
        for p in [
            SolverParams::default(),
            SolverParams::paper(),
            SolverParams { precondition: false, init_constrained: true, ..Default::default() },
        ] {
            let mut options = SolverOptions::default();
            let mut parser = lexopt::Parser::from_args(args_of(&p));
            while let Some(Token::Long(name)) = args::next_token(&mut parser).expect("tokens") {
                assert!(options.parse(&name, &mut parser).expect("an option"), "{name}");
            }
            assert_eq!(options.params().expect("valid"), p);
        }
    }

    /// One solve gives one row whose columns the spread row reads; the spread row reports medians and ranges.
    #[test]
    fn rows_and_their_spread() {
        let params = SolverParams { max_iterations: 3, ..Default::default() };
        let rows: Vec<Vec<String>> = (0..3)
            .map(|seed| {
                let row = solve_one("ball", params, &TetraParams::default(), seed).expect("a row");
                row.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()
            })
            .collect();
        assert!(rows.iter().all(|r| r.len() == 14), "{rows:?}");
        assert_eq!(rows[0][1], "default");
        assert_eq!((rows[1][1].as_str(), rows[2][1].as_str()), ("default, rotation 1", "default, rotation 2"));
        // The rotated copies are the same mesh.
        assert!(rows.iter().all(|r| r[2] == rows[0][2] && r[3] == rows[0][3]), "{rows:?}");
        let spread: Vec<String> = spread_row(&rows, "default")
            .expect("spread")
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect();
        assert_eq!(spread[1], "default: median (range) of 3 orientations");
        assert_eq!(spread[8], "3 (3–3)", "every orientation stops at the cap");
        let mut energies: Vec<f64> = rows.iter().map(|r| r[12].parse().expect("E_f")).collect();
        energies.sort_by(f64::total_cmp);
        assert_eq!(spread[12], format!("{:.2} ({:.2}–{:.2})", energies[1], energies[0], energies[2]));
        // The same problem: after three iterations the energies are within a few per cent.
        assert!(energies[2] < 1.1 * energies[0], "{energies:?}");
    }
}
