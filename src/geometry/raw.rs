//! A tet mesh as read or generated, before it is checked.

use super::mesh::{MeshError, MeshReport, TetMesh};
use glam::DVec3;

/// Vertices and tets as read, before [`TetMesh::new`] checks them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawTetMesh {
    pub vertices: Vec<DVec3>,
    /// 0-based.
    pub tets: Vec<[u32; 4]>,
}

impl RawTetMesh {
    /// Checks and builds the mesh.
    pub fn build(self) -> Result<(TetMesh, MeshReport), MeshError> {
        TetMesh::new(self.vertices, self.tets)
    }
}

/// Faces that belong to one tet only, oriented outward (for positive tets).
pub fn boundary_faces(tets: &[[u32; 4]]) -> Vec<[u32; 3]> {
    let mut keys: Vec<([u32; 3], [u32; 3])> = Vec::with_capacity(4 * tets.len());
    for t in tets {
        for local in super::mesh::FACE_OF_TET {
            let f = local.map(|l| t[l]);
            let mut k = f;
            k.sort_unstable();
            keys.push((k, f));
        }
    }
    keys.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < keys.len() {
        let mut j = i + 1;
        while j < keys.len() && keys[j].0 == keys[i].0 {
            j += 1;
        }
        if j - i == 1 {
            out.push(keys[i].1);
        }
        i = j;
    }
    out
}
