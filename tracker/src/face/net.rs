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
        let mut reader = std::io::Cursor::new(bytes);
        let model = tract_onnx::onnx()
            .model_for_read(&mut reader)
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
