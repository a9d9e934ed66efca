//! Command-line parsing shared by the `crossframe` commands (and the benchmark example, which includes this file):
//! a usage error type (exit code 2), number parsing, and the solver and tetrahedralizer option groups.

use crossframe::field::optimize::{BoundaryMode, InitSpace, SolverKind, SolverParams};
use crossframe::geometry::math::short_number;
use crossframe::tetrahedralize::{TetSize, TetraParams, MAX_TARGET_TETS};
use lexopt::prelude::*;
use std::path::PathBuf;

/// Why a command did not run.
#[derive(Debug)]
pub enum CliError {
    /// The command line is wrong (exit code 2); the text names the command's `--help`.
    Usage(String),
    /// The command ran and failed (exit code 1).
    Failed(String),
}

impl From<lexopt::Error> for CliError {
    fn from(e: lexopt::Error) -> CliError {
        CliError::Usage(e.to_string())
    }
}

impl From<String> for CliError {
    fn from(message: String) -> CliError {
        CliError::Failed(message)
    }
}

pub type CliResult<T> = Result<T, CliError>;

/// One command-line argument, owned (a `lexopt::Arg` borrows the parser, which the option groups need to read their
/// values). Short options are named by their long forms (`-o` is `out`, `-q` `quiet`, `-h` `help`).
pub enum Token {
    Value(String),
    Long(String),
    Short(char),
}

pub fn next_token(parser: &mut lexopt::Parser) -> CliResult<Option<Token>> {
    Ok(match parser.next()? {
        None => None,
        Some(Value(v)) => Some(Token::Value(v.string()?)),
        Some(Long(name)) => Some(Token::Long(name.to_string())),
        Some(Short('o')) => Some(Token::Long("out".into())),
        Some(Short('q')) => Some(Token::Long("quiet".into())),
        Some(Short('h')) => Some(Token::Long("help".into())),
        Some(Short(c)) => Some(Token::Short(c)),
    })
}

/// The value of an option, as a path.
pub fn path(parser: &mut lexopt::Parser) -> CliResult<PathBuf> {
    Ok(parser.value()?.into())
}

/// An option `command` does not take, as a usage error.
pub fn unknown<T>(token: Token, command: &str) -> CliResult<T> {
    let what = match token {
        Token::Long(name) => format!("invalid option '--{name}'"),
        Token::Short(c) => format!("invalid option '-{c}'"),
        Token::Value(v) => format!("unexpected argument '{v}'"),
    };
    usage(format!("{command}: {what}; see 'crossframe {command} --help'"))
}

pub fn usage<T>(message: impl Into<String>) -> CliResult<T> {
    Err(CliError::Usage(message.into()))
}

pub fn string(parser: &mut lexopt::Parser) -> CliResult<String> {
    Ok(parser.value()?.string()?)
}

pub fn number(parser: &mut lexopt::Parser, name: &str) -> CliResult<f64> {
    let s = parser.value()?.to_string_lossy().to_string();
    let shown: String = s.chars().take(40).collect();
    let more = if s.chars().count() > 40 { "…" } else { "" };
    s.parse::<f64>().or_else(|_| usage(format!("{name} takes a number, not '{shown}{more}'")))
}

/// A whole number ≥ 0 (at most 2⁵³, exact in the f64 `number` parses).
pub fn whole_number(parser: &mut lexopt::Parser, name: &str) -> CliResult<u64> {
    let v = number(parser, name)?;
    if !(v >= 0.0 && v.fract() == 0.0 && v <= (1u64 << 53) as f64) {
        return usage(format!("{name} takes a whole number ≥ 0, not {v}"));
    }
    Ok(v as u64)
}

/// The parameterization's `--size H`: a positive length.
pub fn grid_size(parser: &mut lexopt::Parser) -> CliResult<f64> {
    let h = number(parser, "--size")?;
    if !(h.is_finite() && h > 0.0) {
        return usage(format!("--size takes a positive length, not {}", crossframe::geometry::math::short_number(h)));
    }
    Ok(h)
}

/// The parameterization's `--boundary-bend DEG`, in radians.
pub fn boundary_bend(parser: &mut lexopt::Parser) -> CliResult<f64> {
    let degrees = number(parser, "--boundary-bend")?;
    if !(0.0..=180.0).contains(&degrees) {
        return usage(format!(
            "--boundary-bend takes an angle from 0 to 180 degrees, not {}",
            crossframe::geometry::math::short_number(degrees)
        ));
    }
    Ok(degrees.to_radians())
}

/// One of `choices` (`(name, value)`), by name.
pub fn choice<T: Copy>(parser: &mut lexopt::Parser, name: &str, choices: &[(&str, T)]) -> CliResult<T> {
    let v = string(parser)?;
    match choices.iter().find(|(n, _)| *n == v) {
        Some(&(_, value)) => Ok(value),
        None => {
            let names: Vec<String> = choices.iter().map(|(n, _)| format!("'{n}'")).collect();
            usage(format!("{name} takes {}, not '{v}'", names.join(" or ")))
        }
    }
}

pub const SOLVER_OPTIONS: &str = "\
SOLVER OPTIONS:
  --solver rotation|offset|paper   the optimizer's variables (default rotation); paper: the paper's ZYZ angles and
                                   alignment penalty, with --init-wa 100 --init-space faces --memory 5 unless given
  --boundary aligned|penalty       aligned (default): boundary frames held exactly aligned with their face normal;
                                   penalty: only the paper's w_a·E_a/A term (eq. 13–14) pulls them into alignment
  --wa W                           w_a of eq. 14 (default 1000)
  --init-wa W[,W2]                 w_a of the linear initialization; with W2, solve from both and keep the field with
                                   fewer short singular pieces touching the surface unless that costs more than 5%
                                   of E_f, else the lower E_f (default 10,1000; one weight: one solve)
  --init-space vertices|faces      the linear initialization per vertex (P1, default) or per face node
  --init-constrained               boundary nodes confined to the aligned subspace in the initialization (per face
                                   node, no weight, one solve; needs --boundary aligned)
  --tol T                          stop when −ΔE_f/E_f < T (default 1e-5)
  --init-tol T                     relative residual of the initialization's CG (default 1e-4)
  --max-iters N                    L-BFGS iteration cap (default 5000)
  --memory M                       L-BFGS pairs kept (default 2)
  --no-precondition                rotation solver: H0 = γI instead of the Laplacian preconditioner";

pub const TETRA_OPTIONS: &str = "\
TETRAHEDRALIZER OPTIONS (surfaces and built-in surface models):
  --tets N               about N tets (default 20000)
  --cell H               BCC lattice spacing H instead of a tet count
  --feature-angle DEG    sharp edges: faces meeting at more than DEG degrees (default 35)
  --no-features          do not snap to sharp edges and corners";

pub const INPUT_HELP: &str = "\
INPUT is a tet mesh (Medit .mesh, Gmsh .msh v2/v4.1 ASCII, TetGen .node/.ele, optionally .gz), a surface (.obj,
.stl, .off; tetrahedralized first), or a built-in model: tet meshes ball, box, slab; surfaces cad-part, sphere,
torus, rounded-box, block-with-hole.";

/// The solver options given, applied over the chosen solver's own defaults ([`SolverParams::paper`] for the
/// paper's) by [`SolverOptions::params`].
#[derive(Debug, Clone, Default)]
pub struct SolverOptions {
    pub kind: Option<SolverKind>,
    pub boundary: Option<BoundaryMode>,
    pub w_a: Option<f64>,
    /// `--init-wa W[,W2]`: the first weight and the second (`None`: one solve).
    pub init_w_a: Option<(f64, Option<f64>)>,
    pub init_space: Option<InitSpace>,
    pub init_constrained: bool,
    pub tolerance: Option<f64>,
    pub init_tolerance: Option<f64>,
    pub max_iterations: Option<usize>,
    pub memory: Option<usize>,
    pub no_precondition: bool,
}

impl SolverOptions {
    /// Takes `arg` if it is a solver option (`Ok(false)`: not one).
    pub fn parse(&mut self, name: &str, parser: &mut lexopt::Parser) -> CliResult<bool> {
        match name {
            "solver" => {
                let kinds =
                    [("rotation", SolverKind::Rotation), ("offset", SolverKind::Offset), ("paper", SolverKind::Paper)];
                self.kind = Some(choice(parser, "--solver", &kinds)?);
            }
            "boundary" => {
                let modes = [("aligned", BoundaryMode::Aligned), ("penalty", BoundaryMode::Penalty)];
                self.boundary = Some(choice(parser, "--boundary", &modes)?);
            }
            "init-space" => {
                let spaces = [("vertices", InitSpace::Vertices), ("faces", InitSpace::Faces)];
                self.init_space = Some(choice(parser, "--init-space", &spaces)?);
            }
            "wa" => self.w_a = Some(number(parser, "--wa")?),
            "init-wa" => {
                let s = parser.value()?.to_string_lossy().to_string();
                let weight = |w: &str| {
                    w.trim()
                        .parse::<f64>()
                        .or_else(|_| usage(format!("--init-wa takes W or W,W2 (numbers), not '{s}'")))
                };
                self.init_w_a = Some(match s.split_once(',') {
                    Some((a, b)) => (weight(a)?, Some(weight(b)?)),
                    None => (weight(&s)?, None),
                });
            }
            "tol" => self.tolerance = Some(number(parser, "--tol")?),
            "init-tol" => self.init_tolerance = Some(number(parser, "--init-tol")?),
            "max-iters" => {
                let v = whole_number(parser, "--max-iters")?;
                self.max_iterations = Some(usize::try_from(v).unwrap_or(usize::MAX));
            }
            "memory" => {
                let v = number(parser, "--memory")?;
                if !(v >= 1.0 && v.fract() == 0.0) {
                    return usage(format!("--memory takes a whole number ≥ 1, not {v}"));
                }
                self.memory = Some(v as usize);
            }
            "init-constrained" => self.init_constrained = true,
            "no-precondition" => self.no_precondition = true,
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// The parameters: the chosen solver's defaults with the options given over them, checked.
    pub fn params(&self) -> CliResult<SolverParams> {
        self.params_for(self.kind.unwrap_or_default())
    }

    /// [`SolverOptions::params`] for solver `kind` whatever `--solver` said.
    pub fn params_for(&self, kind: SolverKind) -> CliResult<SolverParams> {
        let mut p = if kind == SolverKind::Paper { SolverParams::paper() } else { SolverParams::default() };
        p.kind = kind;
        p.boundary = self.boundary.unwrap_or(p.boundary);
        p.alignment_weight = self.w_a.unwrap_or(p.alignment_weight);
        if let Some((first, second)) = self.init_w_a {
            (p.init_alignment_weight, p.second_init_alignment_weight) = (first, second);
        }
        p.init_space = self.init_space.unwrap_or(p.init_space);
        p.init_constrained |= self.init_constrained;
        p.tolerance = self.tolerance.unwrap_or(p.tolerance);
        p.init_tolerance = self.init_tolerance.unwrap_or(p.init_tolerance);
        p.max_iterations = self.max_iterations.unwrap_or(p.max_iterations);
        p.lbfgs_memory = self.memory.unwrap_or(p.lbfgs_memory);
        p.precondition &= !self.no_precondition;
        if p.init_constrained {
            if p.boundary != BoundaryMode::Aligned {
                return usage("--init-constrained confines boundary frames to their aligned subspace: it needs --boundary aligned");
            }
            if self.init_w_a.is_some() || self.init_space.is_some() {
                return usage(
                    "--init-constrained solves the initialization per face node and without a weight: drop --init-wa and \
                     --init-space",
                );
            }
        }
        p.validate().map_err(|e| CliError::Usage(e.to_string()))?;
        Ok(p)
    }
}

/// Takes `arg` into `tetra` if it is a tetrahedralizer option (`Ok(false)`: not one).
pub fn parse_tetra_option(tetra: &mut TetraParams, name: &str, parser: &mut lexopt::Parser) -> CliResult<bool> {
    match name {
        "tets" => {
            let v = number(parser, "--tets")?;
            if !(v >= 1.0 && v.fract() == 0.0 && v <= MAX_TARGET_TETS as f64) {
                return usage(format!("--tets takes a whole number from 1 to {MAX_TARGET_TETS}, not {v}"));
            }
            tetra.size = TetSize::Count(v as usize);
        }
        "cell" => {
            let v = number(parser, "--cell")?;
            if !(v > 0.0 && v.is_finite()) {
                return usage(format!("--cell takes a positive length, not {}", short_number(v)));
            }
            tetra.size = TetSize::Cell(v);
        }
        "feature-angle" => {
            let v = number(parser, "--feature-angle")?;
            if !(0.0..=180.0).contains(&v) {
                return usage(format!("--feature-angle takes degrees from 0 to 180, not {}", short_number(v)));
            }
            tetra.feature_angle_degrees = v;
        }
        "no-features" => tetra.snap_features = false,
        _ => return Ok(false),
    }
    Ok(true)
}

/// Exactly one positional argument.
pub fn single(positional: Vec<String>, command: &str, what: &str) -> CliResult<String> {
    match <[String; 1]>::try_from(positional) {
        Ok([one]) => Ok(one),
        Err(v) if v.is_empty() => usage(format!("{command} needs {what}; see 'crossframe {command} --help'")),
        Err(_) => usage(format!("{command} takes one {what}; see 'crossframe {command} --help'")),
    }
}
