//! Deterministic decimation of the official SO-101 meshes, run once by the set-up.
//!
//! The stock meshes (322 k triangles) make software rendering 10–60× slower. Each mesh is
//! welded on a 1.5 mm grid (merging near-duplicate vertices), then simplified with
//! meshoptimizer to at most `MAX_FACES` triangles. Visual meshes only move the picture: the
//! arm's kinematics come from the MJCF bodies and joints, which are untouched.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};

use crate::SimError;

/// Weld grid, metres.
pub const GRID_M: f32 = 0.0015;
/// Triangle budget per mesh.
pub const MAX_FACES: usize = 1500;

/// What decimating one mesh did.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshReport {
    /// File name.
    pub name: String,
    /// Triangles before and after.
    pub faces_before: usize,
    pub faces_after: usize,
    /// Axis-aligned bounding boxes (min, max) before and after, metres.
    pub bbox_before: [[f32; 3]; 2],
    pub bbox_after: [[f32; 3]; 2],
}

/// Decimates every `.stl` of `from` into `out` (same file names), in sorted order.
pub fn decimate_dir(from: &Path, out: &Path) -> Result<Vec<MeshReport>, SimError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(from)
        .map_err(|source| SimError::Io {
            path: from.to_owned(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("stl")))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(SimError::MissingFile {
            path: from.to_owned(),
            what: "official SO-101 meshes",
        });
    }
    std::fs::create_dir_all(out).map_err(|source| SimError::Io {
        path: out.to_owned(),
        source,
    })?;
    files
        .iter()
        .map(|f| decimate_file(f, &out.join(f.file_name().unwrap_or_default())))
        .collect()
}

/// Decimates one binary or ASCII STL file.
pub fn decimate_file(input: &Path, output: &Path) -> Result<MeshReport, SimError> {
    let mesh_err = |message: String| SimError::Mesh {
        path: input.to_owned(),
        message,
    };
    let file = File::open(input).map_err(|source| SimError::Io {
        path: input.to_owned(),
        source,
    })?;
    let mesh = stl_io::read_stl(&mut BufReader::new(file)).map_err(|e| mesh_err(e.to_string()))?;
    let vertices: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| v.0).collect();
    let triangles: Vec<[usize; 3]> = mesh.faces.iter().map(|f| f.vertices).collect();
    let (welded, indices) = weld(&vertices, &triangles);
    let target = (MAX_FACES * 3).min(indices.len());
    let simplified = if indices.len() > MAX_FACES * 3 {
        meshopt::simplify_decoder(
            &indices,
            &welded,
            target,
            0.02,
            meshopt::SimplifyOptions::None,
            None,
        )
    } else {
        indices.clone()
    };
    if simplified.is_empty() {
        return Err(mesh_err("simplification left no triangles".into()));
    }
    let tris: Vec<stl_io::Triangle> = simplified
        .chunks_exact(3)
        .map(|t| {
            let v = [
                welded[t[0] as usize],
                welded[t[1] as usize],
                welded[t[2] as usize],
            ];
            stl_io::Triangle {
                normal: stl_io::Normal::new(normal(v)),
                vertices: v.map(stl_io::Vertex::new),
            }
        })
        .collect();
    let out = File::create(output).map_err(|source| SimError::Io {
        path: output.to_owned(),
        source,
    })?;
    stl_io::write_stl(&mut BufWriter::new(out), tris.iter()).map_err(|source| SimError::Io {
        path: output.to_owned(),
        source,
    })?;
    let used: Vec<[f32; 3]> = simplified.iter().map(|&i| welded[i as usize]).collect();
    Ok(MeshReport {
        name: input
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        faces_before: triangles.len(),
        faces_after: simplified.len() / 3,
        bbox_before: bbox(&vertices),
        bbox_after: bbox(&used),
    })
}

/// Snaps vertices to the weld grid and merges those that land in the same cell (first one
/// wins, in input order: deterministic); drops triangles that collapse.
fn weld(vertices: &[[f32; 3]], triangles: &[[usize; 3]]) -> (Vec<[f32; 3]>, Vec<u32>) {
    let mut cell_index: HashMap<[i64; 3], u32> = HashMap::new();
    let mut welded = Vec::new();
    let remap: Vec<u32> = vertices
        .iter()
        .map(|v| {
            let key = v.map(|c| (c / GRID_M).round() as i64);
            *cell_index.entry(key).or_insert_with(|| {
                welded.push(*v);
                (welded.len() - 1) as u32
            })
        })
        .collect();
    let mut indices = Vec::with_capacity(triangles.len() * 3);
    for t in triangles {
        let [a, b, c] = t.map(|i| remap[i]);
        if a != b && b != c && a != c {
            indices.extend_from_slice(&[a, b, c]);
        }
    }
    (welded, indices)
}

fn normal([a, b, c]: [[f32; 3]; 3]) -> [f32; 3] {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 {
        n.map(|x| x / len)
    } else {
        [0.0, 0.0, 1.0]
    }
}

fn bbox(points: &[[f32; 3]]) -> [[f32; 3]; 2] {
    let mut b = [[f32::INFINITY; 3], [f32::NEG_INFINITY; 3]];
    for p in points {
        for i in 0..3 {
            b[0][i] = b[0][i].min(p[i]);
            b[1][i] = b[1][i].max(p[i]);
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weld_merges_close_vertices_and_drops_collapsed_triangles() {
        let v = [
            [0.0, 0.0, 0.0],
            [0.0004, 0.0, 0.0],
            [0.01, 0.0, 0.0],
            [0.0, 0.01, 0.0],
        ];
        let (w, idx) = weld(&v, &[[0, 1, 2], [0, 2, 3]]);
        assert_eq!(w.len(), 3);
        assert_eq!(idx, vec![0, 1, 2]);
    }
}
