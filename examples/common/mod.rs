//! What the examples share: the tet mesh named by the first command-line argument.

/// The path given as the first argument and its mesh, built (`None`, after a message on stderr, when the argument is
/// missing or the file cannot be read or built).
pub fn mesh_from_first_argument(example: &str) -> Option<(String, crossframe::geometry::mesh::TetMesh)> {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: {example} MESH");
        return None;
    };
    match crossframe::io::read_tet_mesh_file(path.as_ref()).map(|m| m.build()) {
        Ok(Ok((mesh, _))) => Some((path, mesh)),
        Ok(Err(e)) => {
            eprintln!("cannot build {path}: {e}");
            None
        }
        Err(e) => {
            eprintln!("cannot read {path}: {e}");
            None
        }
    }
}
