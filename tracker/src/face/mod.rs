//! Finding a face the tracker has never seen: a face detector and a landmark
//! network (MediaPipe's BlazeFace and Face Mesh, as ONNX), and a learned map from
//! the mesh's vertices to a scheme's points, refined by what the image shows
//! around them.

pub mod blazeface;
pub mod crop;
pub mod finder;
pub mod map;
pub mod mesh;
pub mod net;
pub mod refine;
