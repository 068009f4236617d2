//! The one place that runs a neural network: ONNX graphs through `tract`.
//!
//! Models come in as bytes (the core opens no files); a graph is optimised once
//! for its fixed input size and then run on NCHW float tensors.

use tract_onnx::prelude::*;

/// A loaded, optimised network with one NCHW input of fixed size.
pub struct Net {
    plan: std::sync::Arc<TypedSimplePlan>,
    pub channels: usize,
    pub height: usize,
    pub width: usize,
}

impl std::fmt::Debug for Net {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Net({}×{}×{})", self.channels, self.height, self.width)
    }
}

impl Net {
    /// Loads an ONNX graph whose input is `[1, channels, height, width]`.
    pub fn from_onnx(
        bytes: &[u8],
        channels: usize,
        height: usize,
        width: usize,
    ) -> Result<Net, String> {
        let mut proto = tract_onnx::onnx()
            .proto_model_for_read(&mut std::io::Cursor::new(bytes))
            .map_err(|e| format!("not an ONNX graph this runtime reads: {e}"))?;
        if let Some(graph) = proto.graph.as_mut() {
            prelu_as_max_min(graph);
        }
        Net::from_proto(&proto, channels, height, width)
    }

    fn from_proto(
        proto: &tract_onnx::pb::ModelProto,
        channels: usize,
        height: usize,
        width: usize,
    ) -> Result<Net, String> {
        let model = tract_onnx::onnx()
            .model_for_proto_model(proto)
            .map_err(|e| format!("not an ONNX graph this runtime reads: {e}"))?
            .with_input_fact(0, f32::fact([1, channels, height, width]).into())
            .map_err(|e| {
                format!("the graph does not take a 1×{channels}×{height}×{width} input: {e}")
            })?
            .into_optimized()
            .map_err(|e| format!("the graph cannot be prepared: {e}"))?
            .into_runnable()
            .map_err(|e| format!("the graph cannot be prepared: {e}"))?;
        Ok(Net {
            plan: model,
            channels,
            height,
            width,
        })
    }

    /// Runs the graph on `input` (NCHW, `channels·height·width` values); every
    /// output flattened, in the graph's order.
    pub fn run(&self, input: Vec<f32>) -> Result<Vec<Vec<f32>>, String> {
        let expected = self.channels * self.height * self.width;
        if input.len() != expected {
            return Err(format!(
                "the network wants {expected} input values, got {}",
                input.len()
            ));
        }
        let tensor = Tensor::from_shape(&[1, self.channels, self.height, self.width], &input)
            .map_err(|e| e.to_string())?;
        let outputs = self
            .plan
            .run(tvec!(tensor.into()))
            .map_err(|e| format!("the network failed: {e}"))?;
        outputs
            .iter()
            .map(|o| {
                o.try_as_plain_ram()
                    .and_then(|v| v.as_slice::<f32>().map(|s| s.to_vec()))
                    .map_err(|e| format!("the network's output is not f32: {e}"))
            })
            .collect()
    }
}

/// Rewrites every `PRelu(x, a)` as `max(x, 0) + a·min(x, 0)`: the same values,
/// and tract runs the element-wise form faster (the face mesh, whose 37 PRelu
/// are most of its non-convolution time: 8.0 → 7.0 ms a pass on one thread).
fn prelu_as_max_min(graph: &mut tract_onnx::pb::GraphProto) {
    use tract_onnx::pb::{tensor_proto::DataType, NodeProto, TensorProto};
    let is_prelu =
        |n: &NodeProto| n.op_type == "PRelu" && n.input.len() == 2 && n.output.len() == 1;
    if !graph.node.iter().any(is_prelu) {
        return;
    }
    let zero = "mimic_prelu_zero".to_string();
    graph.initializer.push(TensorProto {
        name: zero.clone(),
        dims: vec![1],
        data_type: DataType::Float as i32,
        float_data: vec![0.0],
        ..Default::default()
    });
    let mut nodes = Vec::with_capacity(graph.node.len() * 2);
    for (k, n) in std::mem::take(&mut graph.node).into_iter().enumerate() {
        if !is_prelu(&n) {
            nodes.push(n);
            continue;
        }
        let name = |part: &str| format!("mimic_prelu{k}_{part}");
        let node = |op: &str, input: Vec<String>, output: String| NodeProto {
            name: format!("{output}_{op}"),
            op_type: op.to_string(),
            input,
            output: vec![output],
            ..Default::default()
        };
        let (x, a, y) = (n.input[0].clone(), n.input[1].clone(), n.output[0].clone());
        nodes.push(node("Max", vec![x.clone(), zero.clone()], name("pos")));
        nodes.push(node("Min", vec![x, zero.clone()], name("neg")));
        nodes.push(node("Mul", vec![name("neg"), a], name("scaled")));
        nodes.push(node("Add", vec![name("pos"), name("scaled")], y));
    }
    graph.node = nodes;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh_proto() -> tract_onnx::pb::ModelProto {
        // Compiled in (the method's modules touch no files, tests included).
        let bytes: &[u8] = include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/default/face_landmark.onnx"
        ));
        tract_onnx::onnx()
            .proto_model_for_read(&mut std::io::Cursor::new(bytes))
            .expect("an ONNX graph")
    }

    #[test]
    fn the_prelu_rewrite_leaves_the_mesh_outputs_as_they_were() {
        let original = mesh_proto();
        let mut rewritten = original.clone();
        prelu_as_max_min(rewritten.graph.as_mut().unwrap());
        let count = |p: &tract_onnx::pb::ModelProto, op: &str| {
            p.graph
                .as_ref()
                .unwrap()
                .node
                .iter()
                .filter(|n| n.op_type == op)
                .count()
        };
        let prelus = count(&original, "PRelu");
        assert!(prelus > 10, "the mesh has {prelus} PRelu");
        assert_eq!(count(&rewritten, "PRelu"), 0);
        assert_eq!(count(&rewritten, "Max"), count(&original, "Max") + prelus);
        let a = Net::from_proto(&original, 3, 192, 192).unwrap();
        let b = Net::from_proto(&rewritten, 3, 192, 192).unwrap();
        // A face-like input in the net's range: smooth, signed.
        let input: Vec<f32> = (0..3 * 192 * 192)
            .map(|i| {
                ((i % 192) as f32 * 0.07).sin() * 0.8 + ((i / 192 % 192) as f32 * 0.05).cos() * 0.2
            })
            .collect();
        let (oa, ob) = (a.run(input.clone()).unwrap(), b.run(input).unwrap());
        assert_eq!(oa.len(), ob.len());
        for (k, (x, y)) in oa.iter().zip(&ob).enumerate() {
            assert_eq!(x.len(), y.len());
            let worst = x
                .iter()
                .zip(y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0f32, f32::max);
            let scale = x.iter().map(|v| v.abs()).fold(0.0f32, f32::max).max(1.0);
            assert!(
                worst <= 1e-5 * scale,
                "output {k}: differs by {worst} (scale {scale})"
            );
        }
    }
}
