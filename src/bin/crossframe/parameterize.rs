//! `crossframe parameterize`: a parameterization guided by a field (paper §3.2), written as a
//! `crossframe-parameterization` file (docs/formats.md); `--check` recomputes a file's quality from the file alone.

use crate::args::{self, parse_tetra_option, CliResult, SolverOptions, Token};
use crate::common;
use crossframe::field::optimize::SolverParams;
use crossframe::io::{FieldFile, ParameterizationFile};
use crossframe::parameterization::{self, quality, Mode, ParameterizationParams, Parameterizer};
use crossframe::tetrahedralize::TetraParams;
use crossframe::TetMesh;
use glam::DMat3;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

pub const USAGE: &str = "crossframe parameterize FIELD.json|INPUT --out PARAM.json [options]
crossframe parameterize --check PARAM.json

Computes coordinates (u, v, w) per tet corner whose gradients follow the field's frames (paper §3.2): seamless
across a cut through the singular edges, the boundary on iso-surfaces. From a field file, or from a mesh or surface
(the field is solved first, with the solver options below).

  --out PARAM.json, -o   the parameterization file (required)
  --size H               target edge length of the parameter grid (default: 2 × the mean tet edge length)
  --free                 translations across the cut free (the default; Fig. 1's cubes)
  --integer              an integer-grid map: translations, boundary values and the coordinates across singular
                         edges rounded to integers (for hex meshing)
  --boundary-bend DEG    hold a boundary face on an iso-surface unless the surface bends by more than DEG degrees
                         at one of its vertices between faces facing the same frame axis (default 20; 180 holds
                         every face, as published)
  --check PARAM.json     recompute a file's quality figures from its vertices, tets, frames and values alone
  --quiet, -q            no progress line";

pub fn run(parser: &mut lexopt::Parser) -> CliResult<()> {
    let (mut positional, mut out, mut quiet, mut check) = (Vec::new(), None::<PathBuf>, false, None::<PathBuf>);
    let (mut solver, mut tetra) = (SolverOptions::default(), TetraParams::default());
    let mut params = ParameterizationParams::default();
    let mut mode_given = None::<&str>;
    while let Some(token) = args::next_token(parser)? {
        match token {
            Token::Value(v) => positional.push(v),
            Token::Long(name) => match name.as_str() {
                "out" => out = Some(args::path(parser)?),
                "check" => check = Some(args::path(parser)?),
                "quiet" => quiet = true,
                "size" => params.size = Some(args::grid_size(parser)?),
                "free" | "integer" => {
                    let mode = if name == "free" { Mode::Free } else { Mode::Integer };
                    if mode_given.is_some_and(|m| m != name) {
                        return args::usage("--free and --integer exclude each other");
                    }
                    mode_given = Some(if name == "free" { "free" } else { "integer" });
                    params.mode = mode;
                }
                "boundary-bend" => params.boundary_bend = args::boundary_bend(parser)?,
                "help" => {
                    println!("{}", help());
                    return Ok(());
                }
                n if !(solver.parse(n, parser)? || parse_tetra_option(&mut tetra, n, parser)?) => {
                    return args::unknown(Token::Long(n.to_string()), "parameterize")
                }
                _ => {}
            },
            other => return args::unknown(other, "parameterize"),
        }
    }
    if let Some(path) = check {
        if !positional.is_empty() || out.is_some() {
            return args::usage("--check takes one PARAM.json and no other input or --out");
        }
        return Ok(check_file(&path)?);
    }
    let input = args::single(positional, "parameterize", "one FIELD.json or INPUT")?;
    let Some(out) = out else {
        return args::usage("parameterize needs --out PARAM.json; see 'crossframe parameterize --help'");
    };
    let solver = solver.params()?;
    Ok(parameterize(&input, &out, params, solver, &tetra, quiet)?)
}

pub fn help() -> String {
    format!("{USAGE}\n\n{}\n\n{}\n\n{}", args::SOLVER_OPTIONS, args::TETRA_OPTIONS, args::INPUT_HELP)
}

pub fn read_text(path: &Path) -> Result<String, String> {
    let bytes = crossframe::io::read_file_capped(path, crossframe::io::MAX_INPUT_BYTES).map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|_| format!("{}: not UTF-8 text", path.display()))
}

/// The mesh and its face-node frames: read from a field file, or solved.
pub fn field_of(
    input: &str,
    params: SolverParams,
    tetra: &TetraParams,
    quiet: bool,
) -> Result<(TetMesh, Vec<DMat3>), String> {
    if input.to_ascii_lowercase().ends_with(".json") {
        let text = read_text(Path::new(input))?;
        let file = FieldFile::from_json(&text).map_err(|e| format!("{input}: {e}"))?;
        return file.mesh_and_rotations().map_err(|e| format!("{input}: {e}"));
    }
    let (mesh, warnings) = common::load(input, tetra)?;
    for w in &warnings {
        eprintln!("warning: {}", crossframe::io::printable(w));
    }
    let show = !quiet && std::io::stderr().is_terminal();
    let solved = common::run_solver(mesh, params, show)?;
    let rotations = solved.solver.frame_rotations();
    Ok((solved.solver.mesh().clone(), rotations))
}

fn parameterize(
    input: &str,
    out: &Path,
    params: ParameterizationParams,
    solver: SolverParams,
    tetra: &TetraParams,
    quiet: bool,
) -> Result<(), String> {
    let start = std::time::Instant::now();
    let output = common::PendingOutput::create(out, &[input])?;
    let (mesh, frames) = field_of(input, solver, tetra, quiet)?;
    let field_seconds = start.elapsed().as_secs_f64();
    let mut p = Parameterizer::new(mesh, &frames, params).map_err(|e| format!("{input}: {e}"))?;
    drop(frames);
    let show = !quiet && std::io::stderr().is_terminal();
    while !p.is_done() {
        let progress = p.step(0.1);
        if show {
            eprint!("\r\x1b[2Kparameterizing: solve {}  iteration {}", progress.round + 1, progress.iterations);
        }
    }
    if show {
        eprintln!();
    }
    let seconds = start.elapsed().as_secs_f64() - field_seconds;
    let result = p.result().ok_or("the parameterization did not finish")?;
    let mut file = ParameterizationFile::new(p.mesh(), result);
    file.elapsed_s = seconds;
    println!("{}", summary(&file, p.mesh().tets.len(), p.mesh().boundary_faces.len()));
    let peak = common::peak_memory_bytes().map_or("n/a".to_string(), |b| format!("{:.0} MB", b as f64 / 1e6));
    println!("{:.2} s parameterizing ({:.2} s before it)  peak {peak}", seconds, field_seconds);
    output.commit(|w| file.write_json(w))?;
    Ok(())
}

/// One line of figures.
fn summary(file: &ParameterizationFile, tets: usize, boundary_faces: usize) -> String {
    let q = &file.quality;
    let mut line = format!(
        "tets {tets}  mode {}  size {:.4}  cut faces {}  corner copies {}  singular edges {}  flipped tets {} \
         ({:.3}% of the volume; {} near singular edges)  gradient error {:.2}%  distortion median {:.3} p95 {:.3}  \
         seam mismatches {}  boundary faces on iso-surfaces {} of {}",
        match file.mode {
            Mode::Free => "free",
            Mode::Integer => "integer",
        },
        file.size,
        file.cut_faces,
        file.corner_copies,
        file.singular_edges,
        q.flipped_tets,
        100.0 * q.flipped_volume_share,
        q.flipped_near_singular,
        100.0 * q.gradient_error,
        q.distortion_median,
        q.distortion_p95,
        q.seam_mismatches,
        q.boundary_faces_on_iso_surfaces,
        boundary_faces,
    );
    if let Some(i) = &file.integer {
        line.push_str(&format!(
            "  integer: {} quantities, {} rounded, {} implied, {} conflicts, {} re-solves; non-integer seams {}",
            i.candidates, i.rounded, i.implied, i.conflicts, i.rounds, q.non_integer_seams
        ));
    }
    line
}

fn check_file(path: &Path) -> Result<(), String> {
    let name = path.display().to_string();
    let text = read_text(path)?;
    let file = ParameterizationFile::from_json(&text).map_err(|e| format!("{name}: {e}"))?;
    let (mesh, uvw, frames) = file.mesh_and_values().map_err(|e| format!("{name}: {e}"))?;
    let holonomies = parameterization::edge_holonomies(&mesh, &parameterization::face_transitions(&mesh, &frames));
    let near = parameterization::tets_near_singular_edges(&mesh, &holonomies);
    let q = quality::measure(quality::MeasureInput {
        mesh: &mesh,
        uvw: &uvw,
        tet_frames: &frames,
        size: file.size,
        near_singular: &near,
        integer: file.mode == Mode::Integer,
    });
    let mut recomputed = file.clone();
    recomputed.quality = q;
    recomputed.singular_edges = holonomies.len();
    println!("{}", summary(&recomputed, mesh.tets.len(), mesh.boundary_faces.len()));
    let agrees = q.flipped_tets == file.quality.flipped_tets
        && q.seam_mismatches == file.quality.seam_mismatches
        && (q.gradient_error - file.quality.gradient_error).abs() <= 1e-9 * (1.0 + file.quality.gradient_error)
        && q.boundary_faces_on_iso_surfaces == file.quality.boundary_faces_on_iso_surfaces
        && holonomies.len() == file.singular_edges;
    if agrees {
        println!("the file's quality figures agree");
        Ok(())
    } else {
        Err(format!(
            "{name}: the recomputed figures differ from the file's (flipped {} vs {}, seam mismatches {} vs {}, \
             gradient error {:.6} vs {:.6}, singular edges {} vs {})",
            q.flipped_tets,
            file.quality.flipped_tets,
            q.seam_mismatches,
            file.quality.seam_mismatches,
            q.gradient_error,
            file.quality.gradient_error,
            holonomies.len(),
            file.singular_edges
        ))
    }
}
