//! What several commands share: reading any input into a tet mesh, running the solver with progress, and the
//! summaries of a field (also included by the benchmark example).

use crossframe::field::analysis;
use crossframe::field::optimize::{Phase, Solver, SolverParams, StepReport};
use crossframe::generate;
use crossframe::geometry::TetMesh;
use crossframe::io;
use crossframe::tetrahedralize::{self, TetraParams, Tetrahedralization};
use std::io::Write;
use std::path::Path;

pub fn load_builtin(name: &str) -> Result<(TetMesh, Vec<String>), String> {
    let raw = generate::builtin_model(name).ok_or_else(|| format!("no built-in model '{name}'"))?;
    let (mesh, report) = raw.build().map_err(|e| format!("{name}: invalid mesh: {e}"))?;
    Ok((mesh, report.warnings()))
}

pub fn is_surface_path(input: &str) -> bool {
    let lower = input.to_ascii_lowercase();
    let stem = lower.strip_suffix(".gz").unwrap_or(&lower);
    [".obj", ".stl", ".off"].iter().any(|e| stem.ends_with(e))
}

pub fn tetrahedralize_path(input: &str, tetra: &TetraParams) -> Result<Tetrahedralization, String> {
    if !Path::new(input).exists() {
        if let Some(raw) = generate::builtin_surface(input) {
            let surface = crossframe::geometry::surface::clean_surface(raw).map_err(|e| format!("{input}: {e}"))?;
            return tetrahedralize::tetrahedralize_surface(&surface, tetra).map_err(|e| format!("{input}: {e}"));
        }
    }
    let bytes = io::read_file_capped(Path::new(input), io::MAX_INPUT_BYTES).map_err(|e| e.to_string())?;
    tetrahedralize::tetrahedralize_file(input, &bytes, tetra).map_err(|e| format!("{input}: {e}"))
}

/// A read error with the input's name in front, once (file errors already carry the path).
fn named_read_error(input: &str, e: io::ReadError) -> String {
    match e {
        io::ReadError::File { .. } => e.to_string(),
        _ => format!("{input}: {e}"),
    }
}

pub fn load(input: &str, tetra: &TetraParams) -> Result<(TetMesh, Vec<String>), String> {
    load_rotated(input, tetra, 0)
}

/// [`load`], with the vertices rotated by [`crossframe::field::frame::seeded_rotation`]`(seed)` before the mesh is built
/// (seed 0: as read).
pub fn load_rotated(input: &str, tetra: &TetraParams, seed: u64) -> Result<(TetMesh, Vec<String>), String> {
    let path = Path::new(input);
    let (mut raw, mut warnings) = if !path.exists() && generate::BUILTIN_MODELS.contains(&input) {
        (generate::builtin_model(input).ok_or_else(|| format!("no built-in model '{input}'"))?, Vec::new())
    } else if is_surface_path(input) || (!path.exists() && generate::BUILTIN_SURFACES.contains(&input)) {
        let t = tetrahedralize_path(input, tetra)?;
        (t.mesh, t.warnings)
    } else {
        (io::read_tet_mesh_file(path).map_err(|e| named_read_error(input, e))?, Vec::new())
    };
    if seed != 0 {
        let rotation = crossframe::field::frame::seeded_rotation(seed);
        for v in &mut raw.vertices {
            *v = rotation * *v;
        }
    }
    let (mesh, report) = raw.build().map_err(|e| format!("{input}: invalid mesh: {e}"))?;
    warnings.extend(report.warnings());
    Ok((mesh, warnings))
}

pub fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A 24-character bar for `fraction` in [0, 1].
pub fn bar(fraction: f64) -> String {
    let n = (fraction.clamp(0.0, 1.0) * 24.0).round() as usize;
    format!("[{}{}]", "#".repeat(n), "-".repeat(24 - n))
}

pub fn progress_line(r: &StepReport, params: &SolverParams) -> String {
    // Progress on a log scale towards each phase's tolerance.
    let towards =
        |value: f64, tol: f64| if value > 0.0 { (libm::log(value) / libm::log(tol)).clamp(0.0, 1.0) } else { 1.0 };
    let candidate = if r.candidates > 1 { format!("{}/{} ", r.candidate, r.candidates) } else { String::new() };
    candidate
        + &match r.phase {
            Phase::LinearInit => format!(
                "init     {} CG iteration {} (residual {:.1e})",
                bar(towards(r.init_residual, params.init_tolerance)),
                r.init_iterations,
                r.init_residual
            ),
            Phase::Projection => {
                format!("project  {} {:>3.0}% of the face nodes", bar(r.projected), 100.0 * r.projected)
            }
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

pub struct Solved {
    pub solver: Solver,
    pub report: StepReport,
    pub seconds: f64,
    /// Seconds to the start of the optimization (read by the benchmark example).
    #[allow(dead_code)]
    pub init_seconds: f64,
}

pub fn run_solver(mesh: TetMesh, params: SolverParams, show: bool) -> Result<Solved, String> {
    let start = std::time::Instant::now();
    let mut solver = Solver::new(mesh, params).map_err(|e| e.to_string())?;
    let mut init_seconds = 0.0;
    let mut report;
    let mut stderr = std::io::stderr();
    loop {
        // One unit of work per step until the optimization starts, so that the initialization's time is its own.
        let initializing = matches!(solver.phase(), Phase::LinearInit | Phase::Projection);
        report = solver.step(if initializing { 0.0 } else { 0.1 });
        if init_seconds == 0.0 && matches!(report.phase, Phase::Optimization | Phase::Done) {
            init_seconds = start.elapsed().as_secs_f64();
        }
        if show {
            let _ = write!(stderr, "\r\x1b[2K{}", progress_line(&report, &params));
            let _ = stderr.flush();
        }
        if report.done {
            break;
        }
    }
    if show {
        let _ = writeln!(stderr);
    }
    Ok(Solved { solver, report, seconds: start.elapsed().as_secs_f64(), init_seconds })
}

/// ` in 4 pieces (0 short, 0 short touching the surface; 4 closed loops, 0 junctions, 0 interior ends; 0 edges
/// touching the surface, 0 surface vertices, length 8.000; valence 3/5/other 40/0/0)`, or nothing without singular
/// edges.
pub fn describe_singular_graph(g: &analysis::SingularGraph) -> String {
    if g.edges == 0 {
        return String::new();
    }
    let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    format!(
        " in {} ({} short, {} short touching the surface; {}, {}, {}; {} touching the surface, {}, length {:.3}; \
         valence 3/5/other {}/{}/{})",
        plural(g.components, "piece", "pieces"),
        g.short_components,
        g.short_touching_components,
        plural(g.closed_loops, "closed loop", "closed loops"),
        plural(g.junctions, "junction", "junctions"),
        plural(g.interior_ends, "interior end", "interior ends"),
        plural(g.touching_edges, "edge", "edges"),
        plural(g.boundary_vertices, "surface vertex", "surface vertices"),
        g.length,
        g.valence3_edges,
        g.valence5_edges,
        g.other_edges
    )
}

/// Median and 95th percentile (degrees) of the angle between boundary normals and the nearest frame axis.
pub fn alignment_percentiles(mesh: &TetMesh, rotations: &[glam::DMat3]) -> (f64, f64) {
    let mut angles = analysis::boundary_alignment_angles(mesh, rotations);
    if angles.is_empty() {
        return (0.0, 0.0);
    }
    angles.sort_by(f64::total_cmp);
    let at = |q: f64| angles[((angles.len() - 1) as f64 * q).round() as usize].to_degrees();
    (at(0.5), at(0.95))
}

/// glibc's malloc serves blocks below a dynamic threshold from its heap, raising the threshold (up to 32 MB) each
/// time a larger mapped block is freed, and keeps heap blocks after they are freed: the setup's and the
/// initialization's large vectors then stay resident while the optimization allocates its own. A fixed threshold of 2 MB — above
/// the multilevel preconditioner's work vectors on the meshes this tool is meant for, which are reused from one
/// application to the next — returns every larger vector to the system when it is freed. The library leaves the allocator alone; the CLI is a whole program.
pub fn return_freed_vectors_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only sets a malloc parameter; called before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 2 << 20);
    }
}

/// An output file written whole or not at all. [`PendingOutput::create`] runs before the work: it refuses a target
/// that is one of the inputs and creates a temporary file beside the target, so that a path that cannot be written
/// fails at once; [`PendingOutput::commit`] writes, syncs and renames it over the target. Until then, and on any
/// failure, the old target is untouched and the temporary file is removed. A target that exists and is not a
/// regular file (`/dev/null`, a pipe) is written directly.
pub struct PendingOutput {
    target: std::path::PathBuf,
    /// The temporary file and its path, or `None` when writing the target directly.
    temp: Option<(std::path::PathBuf, std::fs::File)>,
}

impl PendingOutput {
    pub fn create(target: &Path, inputs: &[&str]) -> Result<PendingOutput, String> {
        let shown = target.display();
        for input in inputs {
            if same_file(Path::new(input), target) {
                return Err(format!("{shown}: this is the input {input}; write the output to another file"));
            }
        }
        match std::fs::metadata(target) {
            Ok(m) if m.is_dir() => return Err(format!("{shown}: is a folder")),
            Ok(m) if !m.is_file() => return Ok(PendingOutput { target: target.to_path_buf(), temp: None }),
            _ => {}
        }
        let name = target.file_name().ok_or_else(|| format!("{shown}: not a file name"))?;
        let folder = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => std::path::PathBuf::from("."),
        };
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(name);
        temp_name.push(format!(".{}.tmp", std::process::id()));
        let temp = folder.join(temp_name);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| format!("{shown}: cannot be written ({e})"))?;
        Ok(PendingOutput { target: target.to_path_buf(), temp: Some((temp, file)) })
    }

    /// Writes the output with `write` and puts it in place.
    pub fn commit(mut self, write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>) -> Result<(), String> {
        let shown = self.target.display().to_string();
        let fail = |e: std::io::Error| format!("{shown}: {e}");
        match self.temp.take() {
            None => {
                let mut file = std::fs::OpenOptions::new().write(true).open(&self.target).map_err(fail)?;
                write(&mut file).map_err(fail)
            }
            Some((path, file)) => {
                let result = (|| {
                    let mut writer = std::io::BufWriter::new(file);
                    write(&mut writer)?;
                    let file = writer.into_inner().map_err(|e| e.into_error())?;
                    file.sync_all()?;
                    std::fs::rename(&path, &self.target)
                })();
                if result.is_err() {
                    let _ = std::fs::remove_file(&path);
                }
                result.map_err(fail)
            }
        }
    }
}

impl Drop for PendingOutput {
    fn drop(&mut self) {
        if let Some((path, _)) = self.temp.take() {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// Whether `a` and `b` name the same existing file (through any link or path spelling).
fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else { return false };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if ma.dev() == mb.dev() && ma.ino() == mb.ino() {
            return true;
        }
    }
    let _ = (ma, mb);
    matches!((std::fs::canonicalize(a), std::fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y)
}
