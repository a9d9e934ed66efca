//! The `crossframe` command-line tool. Run `crossframe help`.

use crossframe::field::analysis;
use crossframe::field::optimize::{BoundaryMode, InitSpace, Solver, SolverKind, SolverParams, StepReport};
use crossframe::generate;
use crossframe::geometry::mesh::TetMesh;
use crossframe::io::{self, FieldFile};
use crossframe::tetrahedralize::{self, TetSize, TetraParams, Tetrahedralization, MAX_TARGET_TETS};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const USAGE: &str = "\
crossframe — boundary-aligned smooth 3D cross-frame fields (Huang et al. 2011)

USAGE:
  crossframe solve INPUT --out FIELD.json [--wa 1000] [--init-wa 10] [--tol 1e-5] [--max-iters 5000] [--init-tol 1e-4] [--memory 2] [--init-constrained]
                   [--init-space vertices|faces] [--no-precondition]
                   [--solver rotation|offset|paper] [--boundary aligned|penalty] [--quiet]
      --solver paper   the paper's variables (ZYZ angles per node) and alignment penalty only;
                       implies --init-wa 100 --init-space faces --memory 5 unless they are given
      --boundary       aligned (default): boundary frames held exactly aligned with their face normal;
                       penalty: only the paper's w_a·E_a/A term (eq. 13–14) pulls them into alignment
      --init-space     vertices (default): the linear initialization solved per vertex (P1), averaged to
                       the face nodes; faces: per face node, as Algorithm 1 prints it
      --no-precondition  rotation solver: L-BFGS with H0 = γI instead of the Laplacian preconditioner
  crossframe info INPUT [--tets 20000]
  crossframe tetra SURFACE --out OUT.mesh [--tets 20000 | --cell H] [--feature-angle 35] [--no-features]
                                            tetrahedralize a surface and print its quality report
  crossframe energy FIELD.json [--wa W]     recompute E_f from the file alone
  crossframe generate ball|box|slab --out OUT.mesh
  crossframe generate cad-part|sphere|torus|rounded-box|block-with-hole --out OUT.obj
  crossframe bench [--solver rotation|offset|paper] [solve options] [--rotations N] [MESH ...]
                                            one solve per process; without --solver the default and paper
                                            (default meshes: ../shared/meshes/tets/sphere_{19k,101k,196k}.mesh.gz,
                                            fandisk_20k.mesh); --rotations N: also N copies of each mesh under
                                            seeded random rotations, and a row of medians and ranges
  crossframe bench-tetra [SURFACE ...]      tetrahedralize at 20k and 100k tets, print a quality table
                                            (default: ../shared/meshes/surfaces/{sphere,fandisk,bunny,rockerarm}.obj)
  crossframe help

INPUT is a tet mesh: Medit .mesh, Gmsh .msh (v2, v4.1 ASCII), TetGen .node/.ele, optionally .gz;
a surface (.obj, .stl, .off), tetrahedralized first (--tets, --cell, --feature-angle apply);
or the name of a built-in model: tet meshes ball, box, slab; surfaces (tetrahedralized)
cad-part, sphere, torus, rounded-box, block-with-hole.";

fn main() -> ExitCode {
    return_freed_vectors_to_the_system();
    // On a thread of rayon's pool, so that rayon's parallel regions start from a worker (`Solver::step` does so
    // itself; this covers the rest: reading, tetrahedralization, analysis).
    match crossframe::parallel::run_on_worker(run) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("crossframe: {message}");
            ExitCode::FAILURE
        }
    }
}

/// glibc's malloc serves blocks below a dynamic threshold from its heap, raising the threshold (up to 32 MB) each
/// time a larger mapped block is freed, and keeps heap blocks after they are freed: the setup's and the
/// initialization's large vectors then stay resident while the optimization allocates its own (13 MB of the resident
/// peak on sphere_196k, 172 → 159 MB). A fixed threshold of 2 MB — above the multilevel preconditioner's work
/// vectors (1.2 MB there, reused from one application to the next) — returns every larger vector to the system
/// when it is freed. The library leaves the allocator alone; the CLI is a whole program.
fn return_freed_vectors_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only sets a malloc parameter; called before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 2 << 20);
    }
}

fn run() -> Result<(), String> {
    use lexopt::prelude::*;
    let mut parser = lexopt::Parser::from_env();
    let command = match parser.next().map_err(|e| e.to_string())? {
        Some(Value(v)) => v.string().map_err(|e| e.to_string())?,
        Some(Long("help") | Short('h')) | None => {
            println!("{USAGE}");
            return Ok(());
        }
        Some(other) => return Err(format!("{}\n\n{USAGE}", other.unexpected())),
    };
    let mut positional: Vec<String> = Vec::new();
    let mut out: Option<PathBuf> = None;
    let mut params = SolverParams::default();
    let mut w_a_override: Option<f64> = None;
    let mut init_wa_override: Option<f64> = None;
    let mut init_space_override: Option<InitSpace> = None;
    let mut memory_override: Option<usize> = None;
    let mut solver_given = false;
    let mut quiet = false;
    let mut boundary_override: Option<BoundaryMode> = None;
    let mut tetra = TetraParams::default();
    let mut rotations: u64 = 0;
    let mut rotate_seed: u64 = 0;
    while let Some(arg) = parser.next().map_err(|e| e.to_string())? {
        match arg {
            Value(v) => positional.push(v.string().map_err(|e| e.to_string())?),
            Long("out") | Short('o') => out = Some(parser.value().map_err(|e| e.to_string())?.into()),
            Long("wa") => {
                let v = number(&mut parser, "--wa")?;
                params.alignment_weight = v;
                w_a_override = Some(v);
            }
            Long("init-wa") => init_wa_override = Some(number(&mut parser, "--init-wa")?),
            Long("tol") => params.tolerance = number(&mut parser, "--tol")?,
            Long("init-tol") => params.init_tolerance = number(&mut parser, "--init-tol")?,
            Long("memory") => {
                let v = number(&mut parser, "--memory")?;
                if !(v >= 1.0 && v.fract() == 0.0) {
                    return Err(format!("--memory takes a whole number ≥ 1, not {v}"));
                }
                memory_override = Some(v as usize);
            }
            Long("max-iters") => {
                let v = whole_number(&mut parser, "--max-iters")?;
                params.max_iterations = usize::try_from(v).unwrap_or(usize::MAX);
            }
            Long("solver") => {
                solver_given = true;
                let v: String = parser.value().map_err(|e| e.to_string())?.string().map_err(|e| e.to_string())?;
                params.kind = match v.as_str() {
                    "paper" => SolverKind::Paper,
                    "offset" => SolverKind::Offset,
                    "rotation" => SolverKind::Rotation,
                    other => return Err(format!("--solver takes 'rotation', 'offset' or 'paper', not '{other}'")),
                };
            }
            Long("boundary") => {
                let v: String = parser.value().map_err(|e| e.to_string())?.string().map_err(|e| e.to_string())?;
                boundary_override = Some(match v.as_str() {
                    "aligned" => BoundaryMode::Aligned,
                    "penalty" => BoundaryMode::Penalty,
                    other => return Err(format!("--boundary takes 'aligned' or 'penalty', not '{other}'")),
                });
            }
            Long("init-constrained") => params.init_constrained = true,
            Long("no-precondition") => params.precondition = false,
            Long("init-space") => {
                let v: String = parser.value().map_err(|e| e.to_string())?.string().map_err(|e| e.to_string())?;
                init_space_override = Some(match v.as_str() {
                    "vertices" => InitSpace::Vertices,
                    "faces" => InitSpace::Faces,
                    other => return Err(format!("--init-space takes 'vertices' or 'faces', not '{other}'")),
                });
            }
            Long("tets") => {
                let v = number(&mut parser, "--tets")?;
                if !(v >= 1.0 && v.fract() == 0.0 && v <= MAX_TARGET_TETS as f64) {
                    return Err(format!("--tets takes a whole number from 1 to {MAX_TARGET_TETS}, not {v}"));
                }
                tetra.size = TetSize::Count(v as usize);
            }
            Long("cell") => {
                let v = number(&mut parser, "--cell")?;
                if !(v > 0.0 && v.is_finite()) {
                    return Err(format!("--cell takes a positive length, not {v}"));
                }
                tetra.size = TetSize::Cell(v);
            }
            Long("feature-angle") => {
                let v = number(&mut parser, "--feature-angle")?;
                if !(0.0..=180.0).contains(&v) {
                    return Err(format!("--feature-angle takes degrees from 0 to 180, not {v}"));
                }
                tetra.feature_angle_degrees = v;
            }
            Long("no-features") => tetra.snap_features = false,
            Long("rotations") => rotations = whole_number(&mut parser, "--rotations")?,
            Long("rotate") => rotate_seed = whole_number(&mut parser, "--rotate")?,
            Long("quiet") | Short('q') => quiet = true,
            Long("help") | Short('h') => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(format!("{}\n\n{USAGE}", other.unexpected())),
        }
    }
    // The options given, over the chosen solver's own defaults (`SolverParams::paper()` for the paper's).
    let paper_defaults = SolverParams::paper();
    let as_paper = |p: SolverParams| SolverParams {
        kind: SolverKind::Paper,
        boundary: paper_defaults.boundary,
        init_alignment_weight: paper_defaults.init_alignment_weight,
        init_space: paper_defaults.init_space,
        lbfgs_memory: paper_defaults.lbfgs_memory,
        ..p
    };
    let with_overrides = |mut p: SolverParams| {
        p.boundary = boundary_override.unwrap_or(p.boundary);
        p.init_alignment_weight = init_wa_override.unwrap_or(p.init_alignment_weight);
        p.init_space = init_space_override.unwrap_or(p.init_space);
        p.lbfgs_memory = memory_override.unwrap_or(p.lbfgs_memory);
        p
    };
    if params.kind == SolverKind::Paper {
        params = as_paper(params);
    }
    params = with_overrides(params);
    params.validate().map_err(|e| e.to_string())?;
    // `bench` without --solver: the default and the paper's solver, each with the options given.
    let paper = with_overrides(as_paper(params));
    let bench_variants = if solver_given { vec![params] } else { vec![params, paper] };
    match command.as_str() {
        "solve" => {
            let input = single(&positional, "solve needs one INPUT")?;
            let out = out.ok_or("solve needs --out FIELD.json")?;
            solve(&input, &out, params, &tetra, quiet)
        }
        "info" => info(&single(&positional, "info needs one INPUT")?, &tetra),
        "tetra" => {
            let input = single(&positional, "tetra needs one SURFACE")?;
            let out = out.ok_or("tetra needs --out OUT.mesh")?;
            tetra_command(&input, &out, &tetra)
        }
        "energy" => energy(&single(&positional, "energy needs one FIELD.json")?, w_a_override),
        "generate" => {
            let name = single(&positional, "generate needs a model name")?;
            let out = out.ok_or("generate needs --out OUT.mesh")?;
            if let Some(raw) = generate::builtin_surface(&name) {
                std::fs::write(&out, io::write_obj(&raw.vertices, &raw.triangles))
                    .map_err(|e| format!("{}: {e}", out.display()))?;
                println!("wrote {} ({} triangles)", out.display(), raw.triangles.len());
                return Ok(());
            }
            let (mesh, _) = load_builtin(&name)?;
            std::fs::write(&out, io::write_medit(&mesh)).map_err(|e| format!("{}: {e}", out.display()))?;
            println!("wrote {} ({} tets)", out.display(), mesh.tets.len());
            Ok(())
        }
        "bench" => bench(&positional, &bench_variants, rotations),
        "bench-tetra" => bench_tetra(&positional, &tetra),
        "bench-one" => bench_one(&single(&positional, "bench-one needs one mesh")?, params, &tetra, rotate_seed),
        "help" => {
            println!("{USAGE}");
            Ok(())
        }
        other => Err(format!("unknown command '{other}'\n\n{USAGE}")),
    }
}

fn number(parser: &mut lexopt::Parser, name: &str) -> Result<f64, String> {
    let v = parser.value().map_err(|e| e.to_string())?;
    let s = v.to_string_lossy().to_string();
    s.parse::<f64>().map_err(|_| format!("{name} takes a number, not '{s}'"))
}

/// A whole number ≥ 0 (at most 2⁵³, exact in the f64 `number` parses).
fn whole_number(parser: &mut lexopt::Parser, name: &str) -> Result<u64, String> {
    let v = number(parser, name)?;
    if !(v >= 0.0 && v.fract() == 0.0 && v <= (1u64 << 53) as f64) {
        return Err(format!("{name} takes a whole number ≥ 0, not {v}"));
    }
    Ok(v as u64)
}

fn single(positional: &[String], message: &str) -> Result<String, String> {
    match positional {
        [one] => Ok(one.clone()),
        _ => Err(format!("{message}\n\n{USAGE}")),
    }
}

fn load_builtin(name: &str) -> Result<(TetMesh, Vec<String>), String> {
    let raw = generate::builtin_model(name).ok_or_else(|| format!("no built-in model '{name}'"))?;
    let (mesh, report) = raw.build().map_err(|e| e.to_string())?;
    Ok((mesh, report.warnings()))
}

fn is_surface_path(input: &str) -> bool {
    let lower = input.to_ascii_lowercase();
    let stem = lower.strip_suffix(".gz").unwrap_or(&lower);
    [".obj", ".stl", ".off"].iter().any(|e| stem.ends_with(e))
}

fn tetrahedralize_path(input: &str, tetra: &TetraParams) -> Result<Tetrahedralization, String> {
    if !Path::new(input).exists() {
        if let Some(raw) = generate::builtin_surface(input) {
            let surface = crossframe::geometry::surface::clean_surface(raw).map_err(|e| format!("{input}: {e}"))?;
            return tetrahedralize::tetrahedralize_surface(&surface, tetra).map_err(|e| format!("{input}: {e}"));
        }
    }
    let bytes = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
    tetrahedralize::tetrahedralize_file(input, &bytes, tetra).map_err(|e| format!("{input}: {e}"))
}

fn load(input: &str, tetra: &TetraParams) -> Result<(TetMesh, Vec<String>), String> {
    load_rotated(input, tetra, 0)
}

/// [`load`], with the vertices rotated by [`crossframe::field::frame::seeded_rotation`]`(seed)` before the mesh is built
/// (seed 0: as read).
fn load_rotated(input: &str, tetra: &TetraParams, seed: u64) -> Result<(TetMesh, Vec<String>), String> {
    let path = Path::new(input);
    let (mut raw, mut warnings) = if !path.exists() && generate::BUILTIN_MODELS.contains(&input) {
        (generate::builtin_model(input).ok_or_else(|| format!("no built-in model '{input}'"))?, Vec::new())
    } else if is_surface_path(input) || (!path.exists() && generate::BUILTIN_SURFACES.contains(&input)) {
        let t = tetrahedralize_path(input, tetra)?;
        (t.mesh, t.warnings)
    } else {
        (io::read_tet_mesh_file(path).map_err(|e| format!("{input}: {e}"))?, Vec::new())
    };
    if seed != 0 {
        let rotation = crossframe::field::frame::seeded_rotation(seed);
        for v in &mut raw.vertices {
            *v = rotation * *v;
        }
    }
    let (mesh, report) = raw.build().map_err(|e| format!("{input}: {e}"))?;
    warnings.extend(report.warnings());
    Ok((mesh, warnings))
}

fn info(input: &str, tetra: &TetraParams) -> Result<(), String> {
    let (mesh, warnings) = load(input, tetra)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let (lo, hi) = mesh.bounds();
    let min_volume = mesh.tet_volumes.iter().copied().fold(f64::INFINITY, f64::min);
    println!("vertices        {}", mesh.vertices.len());
    println!("tets            {}", mesh.tets.len());
    println!("face nodes      {} ({} on the boundary)", mesh.face_count(), mesh.boundary_faces.len());
    println!("volume          {:.6e}", mesh.total_volume);
    println!("boundary area   {:.6e}", mesh.boundary_area);
    println!("bounds          [{:.4}, {:.4}, {:.4}] – [{:.4}, {:.4}, {:.4}]", lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
    println!("smallest tet    {min_volume:.3e}");
    Ok(())
}

fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A 24-character bar for `fraction` in [0, 1].
fn bar(fraction: f64) -> String {
    let n = (fraction.clamp(0.0, 1.0) * 24.0).round() as usize;
    format!("[{}{}]", "#".repeat(n), "-".repeat(24 - n))
}

fn progress_line(r: &StepReport, params: &SolverParams) -> String {
    use crossframe::field::optimize::Phase;
    // Progress on a log scale towards each phase's tolerance.
    let towards = |value: f64, tol: f64| if value > 0.0 { (value.ln() / tol.ln()).clamp(0.0, 1.0) } else { 1.0 };
    match r.phase {
        Phase::LinearInit => format!(
            "init     {} CG iteration {} (residual {:.1e})",
            bar(towards(r.init_residual, params.init_tolerance)),
            r.init_iterations,
            r.init_residual
        ),
        Phase::Projection => format!("project  {} {:>3.0}% of the face nodes", bar(r.projected), 100.0 * r.projected),
        Phase::Optimization | Phase::Done => format!(
            "L-BFGS   {} iteration {:>5}  E_f {:.6e}  (E_s/V^⅓ {:.4e}, w_a·E_a/A {:.4e})  −ΔE/E {:.1e}",
            bar(towards(r.relative_decrease, params.tolerance)),
            r.iteration,
            r.energy.total,
            r.energy.smooth,
            r.energy.align,
            r.relative_decrease
        ),
    }
}

struct Solved {
    solver: Solver,
    report: StepReport,
    seconds: f64,
    init_seconds: f64,
}

fn run_solver(mesh: TetMesh, params: SolverParams, show: bool) -> Result<Solved, String> {
    let start = std::time::Instant::now();
    let mut solver = Solver::new(mesh, params).map_err(|e| e.to_string())?;
    let mut init_seconds = 0.0;
    let mut report;
    let mut stderr = std::io::stderr();
    loop {
        // One unit of work per step until the optimization starts, so that the initialization's time is its own.
        let initializing = matches!(
            solver.phase(),
            crossframe::field::optimize::Phase::LinearInit | crossframe::field::optimize::Phase::Projection
        );
        report = solver.step(if initializing { 0.0 } else { 0.1 });
        if init_seconds == 0.0
            && matches!(
                report.phase,
                crossframe::field::optimize::Phase::Optimization | crossframe::field::optimize::Phase::Done
            )
        {
            init_seconds = start.elapsed().as_secs_f64();
        }
        if show {
            let _ = write!(stderr, "\r\x1b[2K{}", progress_line(&report, &params));
            let _ = stderr.flush();
        }
        if report.converged {
            break;
        }
    }
    if show {
        let _ = writeln!(stderr);
    }
    Ok(Solved { solver, report, seconds: start.elapsed().as_secs_f64(), init_seconds })
}

fn solve(input: &str, out: &Path, params: SolverParams, tetra: &TetraParams, quiet: bool) -> Result<(), String> {
    let start = std::time::Instant::now();
    let (mesh, warnings) = load(input, tetra)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let show = !quiet && std::io::stderr().is_terminal();
    let solved = run_solver(mesh, params, show)?;
    let rotations = solved.solver.frame_rotations();
    let mesh = solved.solver.mesh();
    let singular = analysis::find_singular_edges(mesh, &rotations);
    let graph = analysis::summarize_singular_graph(mesh, &singular);
    let (median, p95) = alignment_percentiles(mesh, &rotations);
    let r = solved.report;
    let frames = solved.solver.frames();
    let frame_hash = crossframe::field::frame::hash_frames(&frames);
    let (tet_count, face_count) = (mesh.tets.len(), mesh.face_count());
    let mut file = FieldFile::new(mesh, &frames, r.energy, params.alignment_weight);
    drop(frames);
    file.iterations = r.iteration;
    file.converged = r.stop_reason == Some(crossframe::field::optimize::StopReason::Converged);
    file.elapsed_s = solved.seconds;
    file.solver = Some(format!("{:?}", params.kind).to_lowercase());
    file.stop_reason = r.stop_reason.map(|s| format!("{s:?}"));
    file.singular_edges = Some(singular.iter().map(|s| s.edge).collect());
    // The solver's memory goes before the file is written, and the file is streamed.
    drop(solved);
    std::fs::File::create(out).and_then(|f| file.write_json(f)).map_err(|e| format!("{}: {e}", out.display()))?;
    let peak = peak_memory_bytes().map_or("n/a".to_string(), |b| format!("{:.0} MB", b as f64 / 1e6));
    println!(
        "tets {}  face nodes {}  iterations {}  E_s {:.6e}  E_a {:.6e}  E_f {:.6e}  singular edges {}{}  \
         alignment median {median:.2}° p95 {p95:.2}°  {:.2} s  peak {}  frame hash {:016x}  ({})",
        tet_count,
        face_count,
        r.iteration,
        r.energy.raw_smooth,
        r.energy.raw_align,
        r.energy.total,
        singular.len(),
        describe_singular_graph(&graph),
        start.elapsed().as_secs_f64(),
        peak,
        frame_hash,
        match r.stop_reason {
            Some(crossframe::field::optimize::StopReason::Converged) => "converged",
            Some(crossframe::field::optimize::StopReason::MaxIterations) => "stopped at the iteration cap",
            Some(crossframe::field::optimize::StopReason::LineSearchStalled) => "stopped: no further decrease",
            None => "unfinished",
        }
    );
    Ok(())
}

/// ` in 4 pieces (0 junctions, 0 interior ends, 8 surface vertices, length 8.0)`, or nothing without singular edges.
fn describe_singular_graph(g: &analysis::SingularGraph) -> String {
    if g.edges == 0 {
        return String::new();
    }
    let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    format!(
        " in {} ({}, {}, {}, length {:.3})",
        plural(g.components, "piece", "pieces"),
        plural(g.junctions, "junction", "junctions"),
        plural(g.interior_ends, "interior end", "interior ends"),
        plural(g.boundary_vertices, "surface vertex", "surface vertices"),
        g.length
    )
}

/// Median and 95th percentile (degrees) of the angle between boundary normals and the nearest frame axis.
fn alignment_percentiles(mesh: &TetMesh, rotations: &[glam::DMat3]) -> (f64, f64) {
    let mut angles = analysis::boundary_alignment_angles(mesh, rotations);
    if angles.is_empty() {
        return (0.0, 0.0);
    }
    angles.sort_by(f64::total_cmp);
    let at = |q: f64| angles[((angles.len() - 1) as f64 * q).round() as usize].to_degrees();
    (at(0.5), at(0.95))
}

fn energy(path: &str, w_a: Option<f64>) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let file = FieldFile::from_json(&text).map_err(|e| format!("{path}: {e}"))?;
    let w_a = w_a.unwrap_or(if file.energy.w_a > 0.0 { file.energy.w_a } else { 1e3 });
    let e = io::recompute_energy(&file, w_a).map_err(|e| format!("{path}: {e}"))?;
    // Relative to E_f, or absolute below 1e-9 (a field at the exact minimum 0).
    let rel = (e.total - file.energy.total).abs() / e.total.abs().max(1e-9);
    println!(
        "E_s {:.9e}  E_a {:.9e}  E_f {:.9e}  (w_a {w_a})  file says E_f {:.9e}  relative difference {rel:.2e}",
        e.raw_smooth, e.raw_align, e.total, file.energy.total
    );
    Ok(())
}

fn default_bench_meshes() -> Vec<String> {
    ["sphere_19k.mesh.gz", "sphere_101k.mesh.gz", "sphere_196k.mesh.gz", "fandisk_20k.mesh"]
        .iter()
        .map(|m| format!("../shared/meshes/tets/{m}"))
        .filter(|p| Path::new(p).exists())
        .collect()
}

fn bench(meshes: &[String], variants: &[SolverParams], rotations: u64) -> Result<(), String> {
    let meshes = if meshes.is_empty() { default_bench_meshes() } else { meshes.to_vec() };
    if meshes.is_empty() {
        return Err("no meshes given and ../shared/meshes/tets is not there".into());
    }
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    println!(
        "| mesh | solver | tets | face nodes | read s | init s | L-BFGS s | total s | iterations | evaluations | ms/eval | peak MB | E_f | singular edges |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for m in &meshes {
        for params in variants {
            let mut rows: Vec<Vec<String>> = Vec::new();
            for seed in 0..=rotations {
                // One process per solve, so that the peak memory is that solve's.
                let solver = format!("{:?}", params.kind).to_lowercase();
                let output = std::process::Command::new(&exe)
                    .args(["bench-one", m, "--solver", &solver])
                    .args(["--boundary", &format!("{:?}", params.boundary).to_lowercase()])
                    .args([
                        "--wa",
                        &params.alignment_weight.to_string(),
                        "--init-wa",
                        &params.init_alignment_weight.to_string(),
                    ])
                    .args(["--tol", &params.tolerance.to_string(), "--max-iters", &params.max_iterations.to_string()])
                    .args(["--init-tol", &params.init_tolerance.to_string()])
                    .args(["--memory", &params.lbfgs_memory.to_string()])
                    .args(params.init_constrained.then_some("--init-constrained"))
                    .args((!params.precondition).then_some("--no-precondition"))
                    .args(["--init-space", &format!("{:?}", params.init_space).to_lowercase()])
                    .args(["--rotate", &seed.to_string()])
                    .output()
                    .map_err(|e| e.to_string())?;
                if !output.status.success() {
                    return Err(format!("{m}: {}", String::from_utf8_lossy(&output.stderr)));
                }
                let text = String::from_utf8_lossy(&output.stdout);
                print!("{text}");
                rows.extend(
                    text.lines().map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()),
                );
            }
            if rotations > 0 {
                println!("{}", spread_row(&rows, &solver_label(params))?);
            }
        }
    }
    Ok(())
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

fn bench_one(input: &str, params: SolverParams, tetra: &TetraParams, seed: u64) -> Result<(), String> {
    let t0 = std::time::Instant::now();
    let (mesh, _) = load_rotated(input, tetra, seed)?;
    let read = t0.elapsed().as_secs_f64();
    let (tets, nodes) = (mesh.tets.len(), mesh.face_count());
    let solved = run_solver(mesh, params, false)?;
    let r = solved.report;
    let opt = solved.seconds - solved.init_seconds;
    // The solve's peak (read, initialization, optimization), before the analysis below.
    let peak = peak_memory_bytes().map_or(f64::NAN, |b| b as f64 / 1e6);
    let singular = analysis::find_singular_edges(solved.solver.mesh(), &solved.solver.frame_rotations());
    let name = Path::new(input).file_name().map_or(input.to_string(), |n| n.to_string_lossy().to_string());
    println!(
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
    );
    Ok(())
}

/// `default`, `paper`, or what differs: solver (`, γI` without the preconditioner), boundary, initialization space
/// and weight; then the other options that differ from that preset (memory, tolerances, `w_a`, constrained
/// initialization; not the iteration cap).
fn solver_label(p: &SolverParams) -> String {
    let preconditioned = |q: &SolverParams| q.kind == SolverKind::Rotation && q.precondition;
    let key = |q: &SolverParams| (q.kind, q.boundary, q.init_space, q.init_alignment_weight, preconditioned(q));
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
            p.init_alignment_weight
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

fn print_quality(q: &tetrahedralize::QualityReport) {
    let pct = |x: f64| format!("{:.2}%", 100.0 * x);
    println!("tets                    {}", q.tets);
    println!("vertices                {}", q.vertices);
    println!("inverted tets           {}", q.inverted_tets);
    println!("dihedral min / max      {:.2}° / {:.2}°", q.min_dihedral_degrees, q.max_dihedral_degrees);
    println!("min dihedral off features {:.2}°", q.min_dihedral_away_from_features_degrees);
    println!("tets under 10°          {}", pct(q.share_under_10_degrees));
    println!("volume error            {}", pct(q.volume_error));
    println!(
        "boundary distance       p99 {} max {} (of the bounding-box diagonal)",
        pct(q.boundary_distance_p99),
        pct(q.boundary_distance_max)
    );
    println!(
        "feature length kept     {} of {:.4e} (within {} of the diagonal)",
        pct(q.feature_length_kept),
        q.input_feature_length,
        pct(tetrahedralize::quality::FEATURE_TOLERANCE)
    );
    let g = |g: Option<i64>| g.map_or("n/a".to_string(), |g| g.to_string());
    println!("genus (input / boundary) {} / {}", g(q.input_genus), g(q.boundary_genus));
    println!("boundary manifold       {}", if q.boundary_manifold { "yes" } else { "no" });
}

fn tetra_command(input: &str, out: &Path, tetra: &TetraParams) -> Result<(), String> {
    let start = std::time::Instant::now();
    let t = tetrahedralize_path(input, tetra)?;
    let seconds = start.elapsed().as_secs_f64();
    for w in &t.warnings {
        eprintln!("warning: {w}");
    }
    let (mesh, _) = t.mesh.clone().build().map_err(|e| format!("{input}: the result is not a valid mesh: {e}"))?;
    std::fs::write(out, io::write_medit(&mesh)).map_err(|e| format!("{}: {e}", out.display()))?;
    print_quality(&t.quality);
    println!("cell size               {:.4e}", t.cell_size);
    println!("time                    {seconds:.2} s");
    println!("wrote {}", out.display());
    Ok(())
}

fn bench_tetra(surfaces: &[String], tetra: &TetraParams) -> Result<(), String> {
    let surfaces: Vec<String> = if surfaces.is_empty() {
        ["sphere", "fandisk", "bunny", "rockerarm"]
            .iter()
            .map(|m| format!("../shared/meshes/surfaces/{m}.obj"))
            .filter(|p| Path::new(p).exists())
            .collect()
    } else {
        surfaces.to_vec()
    };
    if surfaces.is_empty() {
        return Err("no surfaces given and ../shared/meshes/surfaces is not there".into());
    }
    println!(
        "| surface | target | tets | s | inverted | min / max dihedral | min dihedral off features | < 10° | \
         volume error | boundary p99 / max | features kept | genus in / out | manifold |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for input in &surfaces {
        let bytes = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
        for n in [20_000usize, 100_000] {
            let params = TetraParams { size: TetSize::Count(n), ..*tetra };
            let start = std::time::Instant::now();
            let t = tetrahedralize::tetrahedralize_file(input, &bytes, &params).map_err(|e| format!("{input}: {e}"))?;
            let seconds = start.elapsed().as_secs_f64();
            let q = &t.quality;
            let g = |g: Option<i64>| g.map_or("–".to_string(), |g| g.to_string());
            let name = Path::new(input).file_name().map_or(input.clone(), |n| n.to_string_lossy().to_string());
            println!(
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
            );
        }
    }
    Ok(())
}
