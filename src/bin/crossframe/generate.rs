//! `crossframe generate`: a built-in model written to a file.

use crate::args::{self, CliResult, Token};
use crate::common;
use crossframe::{generate, io};
use std::path::PathBuf;

pub const USAGE: &str = "crossframe generate MODEL --out FILE

Writes a built-in model: the tet meshes ball, box, slab as Medit .mesh; the surfaces cad-part, sphere, torus,
rounded-box, block-with-hole as .obj (the files in assets/ are this command's output).

  --out FILE, -o   the output file (required)";

pub fn run(parser: &mut lexopt::Parser) -> CliResult<()> {
    let (mut positional, mut out) = (Vec::new(), None::<PathBuf>);
    while let Some(token) = args::next_token(parser)? {
        match token {
            Token::Value(v) => positional.push(v),
            Token::Long(name) => match name.as_str() {
                "out" => out = Some(args::path(parser)?),
                "help" => {
                    println!("{USAGE}");
                    return Ok(());
                }
                _ => return args::unknown(Token::Long(name), "generate"),
            },
            other => return args::unknown(other, "generate"),
        }
    }
    let name = args::single(positional, "generate", "a model name")?;
    let Some(out) = out else { return args::usage("generate needs --out FILE; see 'crossframe generate --help'") };
    if let Some(raw) = generate::builtin_surface(&name) {
        let output = common::PendingOutput::create(&out, &[])?;
        output.commit(|w| w.write_all(io::write_obj(&raw.vertices, &raw.triangles).as_bytes()))?;
        println!("wrote {} ({} triangles)", out.display(), raw.triangles.len());
        return Ok(());
    }
    if generate::builtin_model(&name).is_none() {
        return args::usage(format!("no built-in model '{name}'; see 'crossframe generate --help'"));
    }
    let output = common::PendingOutput::create(&out, &[])?;
    let (mesh, _) = common::load_builtin(&name)?;
    output.commit(|w| w.write_all(io::write_medit(&mesh).as_bytes()))?;
    println!("wrote {} ({} tets)", out.display(), mesh.tets.len());
    Ok(())
}
