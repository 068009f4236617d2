//! Finding a face the tracker has never seen: a face detector and a landmark
//! network (MediaPipe's BlazeFace and Face Mesh, as ONNX), and a learned map from
//! the mesh's vertices to a scheme's points.

pub mod net;
pub mod crop;
pub mod blazeface;
pub mod mesh;
pub mod map;
pub mod finder;
