//! `crossframe hexdom`: a hex-dominant mesh from an integer parameterization (paper §3.2, Fig. 7), written as Medit
//! `.mesh` or legacy VTK, with a report (`crossframe-hexdom-report`, docs/formats.md).

use crate::args::{self, parse_tetra_option, CliResult, SolverOptions, Token};
use crate::common;
use crate::parameterize::{field_of, read_text};
use crossframe::geometry::math::short_number;
use crossframe::hexdom::{self, HexDominantParams, HexDominantReport};
use crossframe::io::{FieldFile, ParameterizationFile, PARAMETERIZATION_FORMAT};
use crossframe::parameterization::{Mode, ParameterizationParams, Parameterizer};
use crossframe::tetrahedralize::TetraParams;
use crossframe::TetMesh;
use glam::DVec3;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

pub const USAGE: &str = "crossframe hexdom FIELD.json|PARAM.json|INPUT --out OUT.mesh|OUT.vtk [options]

A hex-dominant mesh (paper §3.2, Fig. 7): the cells of an integer parameterization that are whole boxes become
hexahedra, the rest is filled with pyramids and tets, conforming. From an integer parameterization file, a field
file (parameterized first) or a mesh or surface (the field is solved first).

  --out OUT, -o          the mesh: Medit (.mesh) or legacy VTK (.vtk), by the name's extension (required)
  --report R.json        the report (default: OUT's name with .json in place of its extension)
  --size H               the grid's cell size (default: half the mean tet edge length; not with PARAM.json)
  --boundary-bend DEG    as for 'crossframe parameterize' (default 20)
  --min-scaled-jacobian S  the least scaled Jacobian of a hexahedron (default 0.3)
  --snap S               parameter values within S cells of an integer are set to it before cutting (0 to 0.25,
                         default 1/16 = 0.0625): fewer slivers at the grid planes, a little more distortion
  --quiet, -q            no progress line";

pub fn help() -> String {
    format!("{USAGE}\n\n{}\n\n{}\n\n{}", args::SOLVER_OPTIONS, args::TETRA_OPTIONS, args::INPUT_HELP)
}

pub fn run(parser: &mut lexopt::Parser) -> CliResult<()> {
    let (mut positional, mut out, mut report, mut quiet) = (Vec::new(), None::<PathBuf>, None::<PathBuf>, false);
    let (mut solver, mut tetra) = (SolverOptions::default(), TetraParams::default());
    let mut params = ParameterizationParams { mode: Mode::Integer, ..ParameterizationParams::default() };
    let mut mesher = HexDominantParams::default();
    while let Some(token) = args::next_token(parser)? {
        match token {
            Token::Value(v) => positional.push(v),
            Token::Long(name) => match name.as_str() {
                "out" => out = Some(args::path(parser)?),
                "report" => report = Some(args::path(parser)?),
                "quiet" => quiet = true,
                "size" => params.size = Some(args::grid_size(parser)?),
                "boundary-bend" => params.boundary_bend = args::boundary_bend(parser)?,
                "min-scaled-jacobian" => {
                    let s = args::number(parser, "--min-scaled-jacobian")?;
                    if !(s > 0.0 && s <= 1.0) {
                        return args::usage(format!(
                            "--min-scaled-jacobian takes a number in (0, 1], not {}",
                            short_number(s)
                        ));
                    }
                    mesher.min_scaled_jacobian = s;
                }
                "snap" => {
                    let s = args::number(parser, "--snap")?;
                    if !(0.0..=0.25).contains(&s) {
                        return args::usage(format!(
                            "--snap takes a number of cells in [0, 0.25], not {}",
                            short_number(s)
                        ));
                    }
                    mesher.snap = s;
                }
                "help" => {
                    println!("{}", help());
                    return Ok(());
                }
                n if !(solver.parse(n, parser)? || parse_tetra_option(&mut tetra, n, parser)?) => {
                    return args::unknown(Token::Long(n.to_string()), "hexdom")
                }
                _ => {}
            },
            other => return args::unknown(other, "hexdom"),
        }
    }
    let input = args::single(positional, "hexdom", "one FIELD.json, PARAM.json or INPUT")?;
    let Some(out) = out else {
        return args::usage("hexdom needs --out OUT.mesh or OUT.vtk; see 'crossframe hexdom --help'");
    };
    let format = match out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("mesh") => Format::Medit,
        Some("vtk") => Format::Vtk,
        _ => return args::usage(format!("{}: the mesh is written as .mesh or .vtk", out.display())),
    };
    let report = report.unwrap_or_else(|| out.with_extension("json"));
    if report == out {
        return args::usage("--report names the mesh itself");
    }
    let solver = solver.params()?;
    let job = Job { input: &input, out: &out, report: &report, format, quiet };
    Ok(hexdom(job, params, mesher, solver, &tetra)?)
}

#[derive(Debug, Clone, Copy)]
enum Format {
    Medit,
    Vtk,
}

struct Job<'a> {
    input: &'a str,
    out: &'a Path,
    report: &'a Path,
    format: Format,
    quiet: bool,
}

/// The report file: the mesher's figures with what they were made from.
#[derive(Serialize)]
struct ReportFile<'a> {
    format: &'static str,
    version: u32,
    input: &'a str,
    mesh: String,
    size: f64,
    snap: f64,
    min_scaled_jacobian: f64,
    tets: usize,
    flipped_tets: usize,
    singular_edges: usize,
    parameterization_seconds: f64,
    mesher_seconds: f64,
    peak_memory_bytes: Option<u64>,
    #[serde(flatten)]
    figures: &'a HexDominantReport,
}

/// An integer parameterization with its mesh and the figures the report repeats.
struct IntegerMap {
    mesh: TetMesh,
    uvw: Vec<[DVec3; 4]>,
    size: f64,
    flipped_tets: usize,
    singular_edges: usize,
}

/// The mesh and an integer parameterization's values: read, or computed from a field.
fn integer_values(
    input: &str,
    params: ParameterizationParams,
    solver: crossframe::field::optimize::SolverParams,
    tetra: &TetraParams,
    quiet: bool,
) -> Result<IntegerMap, String> {
    if input.to_ascii_lowercase().ends_with(".json") {
        let text = read_text(Path::new(input))?;
        if crossframe::io::json_format(&text).as_deref() == Some(PARAMETERIZATION_FORMAT) {
            if params.size.is_some() {
                return Err(format!(
                    "{input}: a parameterization file has its own size; --size is for fields and meshes"
                ));
            }
            let file = ParameterizationFile::from_json(&text).map_err(|e| format!("{input}: {e}"))?;
            if file.mode != Mode::Integer {
                return Err(format!(
                    "{input}: a free parameterization; hex-dominant meshes need an integer one \
                     ('crossframe parameterize --integer', or give the field file)"
                ));
            }
            let (mesh, uvw, _) = file.mesh_and_values().map_err(|e| format!("{input}: {e}"))?;
            let (size, flipped_tets, singular_edges) = (file.size, file.quality.flipped_tets, file.singular_edges);
            return Ok(IntegerMap { mesh, uvw, size, flipped_tets, singular_edges });
        }
        // A field file: checked by its own reader below.
        FieldFile::from_json(&text).map_err(|e| format!("{input}: {e}"))?;
    }
    let (mesh, frames) = field_of(input, solver, tetra, quiet)?;
    let params = ParameterizationParams { size: params.size.or_else(|| Some(hexdom::default_size(&mesh))), ..params };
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
    let size = p.size();
    let result = p.result().ok_or("the parameterization did not finish")?;
    Ok(IntegerMap {
        mesh: p.mesh().clone(),
        uvw: result.uvw.clone(),
        size,
        flipped_tets: result.quality.flipped_tets,
        singular_edges: result.singular_edges,
    })
}

fn hexdom(
    job: Job<'_>,
    params: ParameterizationParams,
    mesher: HexDominantParams,
    solver: crossframe::field::optimize::SolverParams,
    tetra: &TetraParams,
) -> Result<(), String> {
    let Job { input, out, report, format, quiet } = job;
    let output = common::PendingOutput::create(out, &[input])?;
    let report_output = common::PendingOutput::create(report, &[input])?;
    let start = std::time::Instant::now();
    let IntegerMap { mesh, uvw, size, flipped_tets, singular_edges } =
        integer_values(input, params, solver, tetra, quiet)?;
    let before = start.elapsed().as_secs_f64();
    let made = hexdom::hex_dominant(&mesh, &uvw, &mesher).map_err(|e| format!("{input}: {e}"))?;
    let seconds = start.elapsed().as_secs_f64() - before;
    let r = &made.report;
    println!("{}", summary(r));
    let peak = common::peak_memory_bytes();
    println!(
        "{:.2} s meshing ({:.2} s before it)  peak {}",
        seconds,
        before,
        peak.map_or("n/a".to_string(), |b| format!("{:.0} MB", b as f64 / 1e6))
    );
    let text = match format {
        Format::Medit => crossframe::io::write_medit_mixed(&made.mesh),
        Format::Vtk => crossframe::io::write_vtk(&made.mesh, "crossframe hex-dominant mesh"),
    };
    let file = ReportFile {
        format: "crossframe-hexdom-report",
        version: 1,
        input,
        mesh: out.display().to_string(),
        size,
        snap: mesher.snap,
        min_scaled_jacobian: mesher.min_scaled_jacobian,
        tets: mesh.tets.len(),
        flipped_tets,
        singular_edges,
        parameterization_seconds: before,
        mesher_seconds: seconds,
        peak_memory_bytes: peak,
        figures: r,
    };
    let json = serde_json::to_string_pretty(&file).map_err(|e| e.to_string())?;
    output.commit(|w| w.write_all(text.as_bytes()))?;
    report_output.commit(|w| writeln!(w, "{json}"))?;
    Ok(())
}

/// One line of figures.
pub fn summary(r: &HexDominantReport) -> String {
    format!(
        "hexahedra {}  prisms {}  pyramids {}  tetrahedra {}  hex volume {:.1}%  scaled Jacobian min {:.3} median \
         {:.3}  volume {:.6} of {:.6}  inverted {}  non-conforming quads {}  open boundary edges {}  cells {} \
         (hexahedra offered {}, turned to cones {}, cones {}, by pieces {})\nnot in hexahedra (share of the \
         volume): cells with an inverted tet {:.1}%, not boxes at the boundary {:.1}% and inside {:.1}%, boxes of low \
         scaled Jacobian {:.1}%, turned to cones beside pieces {:.1}%, for a face not one quad {:.1}%, a crack \
         {:.1}%, a join {:.1}%",
        r.hexahedra,
        r.prisms,
        r.pyramids,
        r.tetrahedra,
        100.0 * r.hex_volume_share,
        r.hex_min_scaled_jacobian,
        r.hex_median_scaled_jacobian,
        r.volume,
        r.input_volume,
        r.inverted,
        r.nonconforming_quads,
        r.open_boundary_edges,
        r.cells,
        r.assembly.candidates,
        r.assembly.demoted,
        r.assembly.cone_cells,
        r.assembly.piece_cells,
        100.0 * r.volume_loss.flipped,
        100.0 * r.volume_loss.boundary_not_box,
        100.0 * r.volume_loss.interior_not_box,
        100.0 * r.volume_loss.low_jacobian,
        100.0 * r.volume_loss.demoted_beside_pieces,
        100.0 * r.volume_loss.demoted_face_not_quad,
        100.0 * r.volume_loss.demoted_crack,
        100.0 * r.volume_loss.demoted_joined,
    )
}
