//! The learned map from Face Mesh vertices to the 68 iBUG points: each point a
//! weighted sum of a few vertices whose weights sum to one, so the map commutes
//! with any similarity (and affine) motion of the face.

use super::mesh::VERTICES;

/// For each of the 68 points, the vertices it is made of and their weights.
#[derive(Clone, Debug, PartialEq)]
pub struct LandmarkMap {
    pub indices: Vec<Vec<usize>>,
    pub weights: Vec<Vec<f64>>,
}

impl LandmarkMap {
    /// Checks the shape of a map: 68 rows, vertices < 468, weights summing to one.
    pub fn new(indices: Vec<Vec<usize>>, weights: Vec<Vec<f64>>) -> Result<LandmarkMap, String> {
        if indices.len() != 68 || weights.len() != 68 {
            return Err(format!(
                "a landmark map has 68 rows, found {}",
                indices.len()
            ));
        }
        for (j, (ix, w)) in indices.iter().zip(&weights).enumerate() {
            if ix.is_empty() || ix.len() != w.len() {
                return Err(format!(
                    "point {j}: {} vertices and {} weights",
                    ix.len(),
                    w.len()
                ));
            }
            if let Some(&v) = ix.iter().find(|&&v| v >= VERTICES) {
                return Err(format!(
                    "point {j}: vertex {v} is not one of the mesh's {VERTICES}"
                ));
            }
            let s: f64 = w.iter().sum();
            if !s.is_finite() || (s - 1.0).abs() > 1e-3 {
                return Err(format!("point {j}: weights sum to {s}, expected 1"));
            }
        }
        Ok(LandmarkMap { indices, weights })
    }

    /// The 68 points of a mesh (`vertices`: 468, frame pixels).
    pub fn apply(&self, vertices: &[[f64; 3]]) -> Vec<[f64; 2]> {
        self.indices
            .iter()
            .zip(&self.weights)
            .map(|(ix, w)| {
                let mut p = [0.0; 2];
                for (&v, &k) in ix.iter().zip(w) {
                    p[0] += k * vertices[v][0];
                    p[1] += k * vertices[v][1];
                }
                p
            })
            .collect()
    }
}
