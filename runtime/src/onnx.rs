//! ONNX export of the policy and value networks (burn imports ONNX but does not export it).
//!
//! A trained network leaves the project as one self-contained ONNX file per MLP, so that a robot
//! stack (onnxruntime, tract, TensorRT) can run it without burn or this crate. The observation
//! normaliser is folded into the graph: the file takes raw observations, exactly what the
//! environment's state vector holds, and nobody has to copy running statistics by hand.
//!
//! The protobuf messages are declared here with `prost` derives instead of generated from
//! `onnx.proto`: the writer needs a dozen fields, and a build script with `protoc` would be a
//! heavier dependency than the messages themselves.

use std::collections::HashSet;

use prost::Message;
use thiserror::Error;

use crate::learn::net::{Mlp, host};
use crate::learn::normalize::{OBSERVATION_CLIP, RunningMeanStd};

/// The operator set the graph is written against: the first with `Clip` taking its bounds as
/// inputs, and supported by every runtime we care about.
pub const OPSET_VERSION: i64 = 13;
/// IR version 8 (ONNX 1.10): new enough for opset 13, old enough for older runtimes.
pub const IR_VERSION: i64 = 8;
/// The name of the symbolic batch dimension on the graph's input and output.
pub const BATCH_DIM: &str = "batch";
/// Must equal the private `EPSILON` of [`RunningMeanStd::normalize`]; a unit test below guards it.
const NORMALIZE_EPSILON: f64 = 1e-8;

/// The subset of the ONNX protobuf schema that [`mlp_model`] writes.
///
/// Field numbers and types are those of `onnx/onnx.proto` in the onnx/onnx repository (proto2,
/// unchanged for these fields since IR version 3). Scalars are plain (absent means the default),
/// except the attribute values, where presence carries meaning. Repeated integers that the
/// proto2 schema does not mark `packed` are written unpacked, as `protoc` would.
pub mod proto {
    /// `TensorProto.DataType.FLOAT`.
    pub const DATA_TYPE_FLOAT: i32 = 1;
    /// `AttributeProto.AttributeType.FLOAT`.
    pub const ATTRIBUTE_FLOAT: i32 = 1;
    /// `AttributeProto.AttributeType.INT`.
    pub const ATTRIBUTE_INT: i32 = 2;

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ModelProto {
        #[prost(int64, tag = "1")]
        pub ir_version: i64,
        #[prost(string, tag = "2")]
        pub producer_name: String,
        #[prost(string, tag = "3")]
        pub producer_version: String,
        #[prost(string, tag = "6")]
        pub doc_string: String,
        #[prost(message, optional, tag = "7")]
        pub graph: Option<GraphProto>,
        #[prost(message, repeated, tag = "8")]
        pub opset_import: Vec<OperatorSetIdProto>,
        #[prost(message, repeated, tag = "14")]
        pub metadata_props: Vec<StringStringEntryProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct OperatorSetIdProto {
        /// Empty: the default `ai.onnx` domain.
        #[prost(string, tag = "1")]
        pub domain: String,
        #[prost(int64, tag = "2")]
        pub version: i64,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct StringStringEntryProto {
        #[prost(string, tag = "1")]
        pub key: String,
        #[prost(string, tag = "2")]
        pub value: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct GraphProto {
        /// Topologically sorted.
        #[prost(message, repeated, tag = "1")]
        pub node: Vec<NodeProto>,
        #[prost(string, tag = "2")]
        pub name: String,
        #[prost(message, repeated, tag = "5")]
        pub initializer: Vec<TensorProto>,
        #[prost(string, tag = "10")]
        pub doc_string: String,
        #[prost(message, repeated, tag = "11")]
        pub input: Vec<ValueInfoProto>,
        #[prost(message, repeated, tag = "12")]
        pub output: Vec<ValueInfoProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct NodeProto {
        #[prost(string, repeated, tag = "1")]
        pub input: Vec<String>,
        #[prost(string, repeated, tag = "2")]
        pub output: Vec<String>,
        #[prost(string, tag = "3")]
        pub name: String,
        #[prost(string, tag = "4")]
        pub op_type: String,
        #[prost(message, repeated, tag = "5")]
        pub attribute: Vec<AttributeProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct AttributeProto {
        #[prost(string, tag = "1")]
        pub name: String,
        #[prost(float, optional, tag = "2")]
        pub f: Option<f32>,
        #[prost(int64, optional, tag = "3")]
        pub i: Option<i64>,
        /// `AttributeType`: required since IR version 2 to say which value field is in use.
        #[prost(int32, tag = "20")]
        pub r#type: i32,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorProto {
        /// Empty for a scalar.
        #[prost(int64, repeated, packed = "false", tag = "1")]
        pub dims: Vec<i64>,
        #[prost(int32, tag = "2")]
        pub data_type: i32,
        /// Row-major.
        #[prost(float, repeated, tag = "4")]
        pub float_data: Vec<f32>,
        #[prost(string, tag = "8")]
        pub name: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ValueInfoProto {
        #[prost(string, tag = "1")]
        pub name: String,
        #[prost(message, optional, tag = "2")]
        pub r#type: Option<TypeProto>,
        #[prost(string, tag = "3")]
        pub doc_string: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TypeProto {
        #[prost(oneof = "type_proto::Value", tags = "1")]
        pub value: Option<type_proto::Value>,
    }

    pub mod type_proto {
        #[derive(Clone, PartialEq, prost::Oneof)]
        pub enum Value {
            #[prost(message, tag = "1")]
            TensorType(Tensor),
        }

        /// `TypeProto.Tensor`.
        #[derive(Clone, PartialEq, prost::Message)]
        pub struct Tensor {
            #[prost(int32, tag = "1")]
            pub elem_type: i32,
            #[prost(message, optional, tag = "2")]
            pub shape: Option<super::TensorShapeProto>,
        }
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorShapeProto {
        #[prost(message, repeated, tag = "1")]
        pub dim: Vec<tensor_shape_proto::Dimension>,
    }

    pub mod tensor_shape_proto {
        #[derive(Clone, PartialEq, prost::Message)]
        pub struct Dimension {
            #[prost(oneof = "dimension::Value", tags = "1, 2")]
            pub value: Option<dimension::Value>,
        }

        pub mod dimension {
            #[derive(Clone, PartialEq, prost::Oneof)]
            pub enum Value {
                #[prost(int64, tag = "1")]
                DimValue(i64),
                /// A symbolic dimension, such as the batch size.
                #[prost(string, tag = "2")]
                DimParam(String),
            }
        }
    }
}

use proto::tensor_shape_proto::{Dimension, dimension};
use proto::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, StringStringEntryProto,
    TensorProto, TensorShapeProto, TypeProto, ValueInfoProto, type_proto,
};

/// One dense layer, y = x·W + b: `weight` row-major [input, output] (burn's Linear layout).
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub input: usize,
    pub output: usize,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// The observation normaliser folded into the graph: z = clip((x − mean) · inv_std, −clip, clip).
#[derive(Debug, Clone, PartialEq)]
pub struct Normalizer {
    pub mean: Vec<f32>,
    pub inv_std: Vec<f32>,
    pub clip: f32,
}

impl Normalizer {
    /// The normaliser that [`RunningMeanStd::normalize`] applies, in f32.
    ///
    /// `normalize` works in f64; the graph works in f32, so its result can differ by the
    /// rounding of `mean` to f32 times `inv_std` (about 1e-7 of |mean|/std).
    pub fn from_running(stats: &RunningMeanStd) -> Normalizer {
        Normalizer {
            mean: stats.mean.iter().map(|&m| m as f32).collect(),
            inv_std: stats
                .var
                .iter()
                .map(|&v| (1.0 / (v + NORMALIZE_EPSILON).sqrt()) as f32)
                .collect(),
            clip: OBSERVATION_CLIP,
        }
    }
}

/// What [`mlp_model`] writes: a tanh MLP, optionally behind the observation normaliser.
#[derive(Debug, Clone, Copy)]
pub struct MlpGraph<'a> {
    pub name: &'a str,
    pub input: &'a str,
    pub output: &'a str,
    pub normalizer: Option<&'a Normalizer>,
    pub layers: &'a [Dense],
    pub doc: &'a str,
}

/// Why a graph could not be written. Each is a caller's mistake caught before any bytes exist:
/// a runtime would otherwise reject the file much later, or silently compute garbage.
#[derive(Debug, Error, PartialEq)]
pub enum OnnxError {
    #[error("an MLP needs at least one layer")]
    NoLayers,
    #[error(
        "layer {layer}: the weight has {actual} values, expected input × output = {input} × {output}"
    )]
    WeightSize {
        layer: usize,
        input: usize,
        output: usize,
        actual: usize,
    },
    #[error(
        "layer {layer}: the bias has {actual} values, expected the layer's output size {expected}"
    )]
    BiasSize {
        layer: usize,
        expected: usize,
        actual: usize,
    },
    #[error("layer {layer} takes {input} inputs but the layer before it gives {previous}")]
    LayerChain {
        layer: usize,
        input: usize,
        previous: usize,
    },
    #[error(
        "the normaliser has {mean} means and {inv_std} inverse deviations; the first layer takes {expected}"
    )]
    NormalizerSize {
        expected: usize,
        mean: usize,
        inv_std: usize,
    },
    #[error("the normaliser's clip is {clip}; it must be positive")]
    NormalizerClip { clip: f32 },
    #[error("{tensor}[{index}] is {value}: a runtime would carry it into every output")]
    NonFinite {
        tensor: String,
        index: usize,
        value: f32,
    },
    #[error("tensor name {name:?} {problem}")]
    TensorName { name: String, problem: &'static str },
    #[error("metadata key {key:?} appears twice (ONNX asks for distinct keys)")]
    DuplicateMetadata { key: String },
}

/// The ONNX ModelProto bytes of `graph`: opset 13, IR version 8, a symbolic batch dimension
/// "batch" on input and output, tanh between layers (not after the last), producer "zerobot" and
/// its crate version.
pub fn mlp_model(graph: &MlpGraph, metadata: &[(&str, &str)]) -> Result<Vec<u8>, OnnxError> {
    let (first_input, last_output) = check_layers(graph)?;
    let mut writer = GraphWriter::default();

    let mut x = graph.input.to_string();
    if let Some(normalizer) = graph.normalizer {
        x = writer.normalizer(normalizer, &x);
    }
    let last = graph.layers.len() - 1;
    for (i, layer) in graph.layers.iter().enumerate() {
        let output = (i == last).then_some(graph.output);
        x = writer.dense(i, layer, &x, output);
        if i < last {
            x = writer.node("Tanh", &format!("layer{i}.tanh"), &[&x], vec![]);
        }
    }
    check_names(graph, &writer)?;
    let metadata_props = metadata_props(metadata)?;

    let model = ModelProto {
        ir_version: IR_VERSION,
        producer_name: "zerobot".to_string(),
        producer_version: env!("CARGO_PKG_VERSION").to_string(),
        doc_string: graph.doc.to_string(),
        graph: Some(GraphProto {
            node: writer.nodes,
            name: graph.name.to_string(),
            initializer: writer.initializers,
            doc_string: graph.doc.to_string(),
            input: vec![batch_value(graph.input, first_input)],
            output: vec![batch_value(graph.output, last_output)],
        }),
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: OPSET_VERSION,
        }],
        metadata_props,
    };
    Ok(model.encode_to_vec())
}

/// The dense layers of a burn Mlp, read back from its parameters.
///
/// A layer whose parameters cannot be read comes back with empty data, which [`mlp_model`]
/// rejects as a size mismatch rather than writing a wrong network.
pub fn dense_layers(mlp: &Mlp) -> Vec<Dense> {
    mlp.layers
        .iter()
        .map(|layer| {
            // burn's Linear keeps `weight` as [input, output] whatever its storage layout.
            let [input, output] = layer.weight.val().dims();
            Dense {
                input,
                output,
                weight: host(layer.weight.val()),
                bias: layer
                    .bias
                    .as_ref()
                    .map_or_else(|| vec![0.0; output], |bias| host(bias.val())),
            }
        })
        .collect()
}

/// Checks sizes and values; returns the graph's input and output widths.
fn check_layers(graph: &MlpGraph) -> Result<(usize, usize), OnnxError> {
    let (first, last) = match (graph.layers.first(), graph.layers.last()) {
        (Some(first), Some(last)) => (first, last),
        _ => return Err(OnnxError::NoLayers),
    };
    let mut previous = first.input;
    for (layer, dense) in graph.layers.iter().enumerate() {
        if dense.input != previous {
            return Err(OnnxError::LayerChain {
                layer,
                input: dense.input,
                previous,
            });
        }
        if dense.weight.len() != dense.input * dense.output {
            return Err(OnnxError::WeightSize {
                layer,
                input: dense.input,
                output: dense.output,
                actual: dense.weight.len(),
            });
        }
        if dense.bias.len() != dense.output {
            return Err(OnnxError::BiasSize {
                layer,
                expected: dense.output,
                actual: dense.bias.len(),
            });
        }
        check_finite(&format!("layer{layer}.weight"), &dense.weight)?;
        check_finite(&format!("layer{layer}.bias"), &dense.bias)?;
        previous = dense.output;
    }
    if let Some(normalizer) = graph.normalizer {
        if normalizer.mean.len() != first.input || normalizer.inv_std.len() != first.input {
            return Err(OnnxError::NormalizerSize {
                expected: first.input,
                mean: normalizer.mean.len(),
                inv_std: normalizer.inv_std.len(),
            });
        }
        check_finite("normalizer.mean", &normalizer.mean)?;
        check_finite("normalizer.inv_std", &normalizer.inv_std)?;
        check_finite("normalizer.clip", &[normalizer.clip])?;
        if normalizer.clip <= 0.0 {
            return Err(OnnxError::NormalizerClip {
                clip: normalizer.clip,
            });
        }
    }
    Ok((first.input, last.output))
}

fn check_finite(tensor: &str, values: &[f32]) -> Result<(), OnnxError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(OnnxError::NonFinite {
            tensor: tensor.to_string(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// The caller's input and output names must not collide with each other or with the names the
/// writer made up, or the graph would wire a value to the wrong place.
fn check_names(graph: &MlpGraph, writer: &GraphWriter) -> Result<(), OnnxError> {
    let bad = |name: &str, problem| {
        Err(OnnxError::TensorName {
            name: name.to_string(),
            problem,
        })
    };
    for name in [graph.input, graph.output] {
        if name.is_empty() {
            return bad(name, "is empty");
        }
        if writer.internal.contains(name) {
            return bad(name, "is also the name of a tensor inside the graph");
        }
    }
    if graph.input == graph.output {
        return bad(graph.input, "names both the input and the output");
    }
    Ok(())
}

fn metadata_props(metadata: &[(&str, &str)]) -> Result<Vec<StringStringEntryProto>, OnnxError> {
    let mut seen = HashSet::new();
    metadata
        .iter()
        .map(|&(key, value)| {
            if !seen.insert(key) {
                return Err(OnnxError::DuplicateMetadata {
                    key: key.to_string(),
                });
            }
            Ok(StringStringEntryProto {
                key: key.to_string(),
                value: value.to_string(),
            })
        })
        .collect()
}

/// Nodes and initializers in topological order, and every name the writer made up.
#[derive(Default)]
struct GraphWriter {
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
    internal: HashSet<String>,
}

impl GraphWriter {
    /// Sub → Mul → Clip; returns the normalised value's name.
    fn normalizer(&mut self, normalizer: &Normalizer, x: &str) -> String {
        let width = normalizer.mean.len() as i64;
        let mean = self.initializer("normalizer.mean", vec![width], normalizer.mean.clone());
        let inv_std = self.initializer(
            "normalizer.inv_std",
            vec![width],
            normalizer.inv_std.clone(),
        );
        // Opset 13's Clip takes its bounds as scalar tensor inputs, not attributes.
        let min = self.initializer("normalizer.min", vec![], vec![-normalizer.clip]);
        let max = self.initializer("normalizer.max", vec![], vec![normalizer.clip]);
        let centered = self.node("Sub", "normalizer.sub", &[x, &mean], vec![]);
        let scaled = self.node("Mul", "normalizer.mul", &[&centered, &inv_std], vec![]);
        self.node("Clip", "normalizer.clip", &[&scaled, &min, &max], vec![])
    }

    /// One Gemm, y = x·W + b with W as [input, output] (transB = 0); returns y's name, which is
    /// `output` where given.
    fn dense(&mut self, i: usize, layer: &Dense, x: &str, output: Option<&str>) -> String {
        let weight = self.initializer(
            &format!("layer{i}.weight"),
            vec![layer.input as i64, layer.output as i64],
            layer.weight.clone(),
        );
        let bias = self.initializer(
            &format!("layer{i}.bias"),
            vec![layer.output as i64],
            layer.bias.clone(),
        );
        // Written out although they are the defaults, so that a reader of the file (Netron,
        // `onnx.helper.printable_graph`) sees the weight layout without knowing Gemm's defaults.
        let attributes = vec![
            float_attribute("alpha", 1.0),
            float_attribute("beta", 1.0),
            int_attribute("transA", 0),
            int_attribute("transB", 0),
        ];
        let name = format!("layer{i}.gemm");
        match output {
            Some(output) => {
                self.push_node("Gemm", &name, &[x, &weight, &bias], output, attributes);
                output.to_string()
            }
            None => self.node("Gemm", &name, &[x, &weight, &bias], attributes),
        }
    }

    fn initializer(&mut self, name: &str, dims: Vec<i64>, float_data: Vec<f32>) -> String {
        self.internal.insert(name.to_string());
        self.initializers.push(TensorProto {
            dims,
            data_type: proto::DATA_TYPE_FLOAT,
            float_data,
            name: name.to_string(),
        });
        name.to_string()
    }

    /// A node whose single output is named after the node; returns that name.
    fn node(
        &mut self,
        op_type: &str,
        name: &str,
        inputs: &[&str],
        attribute: Vec<AttributeProto>,
    ) -> String {
        self.internal.insert(name.to_string());
        self.push_node(op_type, name, inputs, name, attribute);
        name.to_string()
    }

    fn push_node(
        &mut self,
        op_type: &str,
        name: &str,
        inputs: &[&str],
        output: &str,
        attribute: Vec<AttributeProto>,
    ) {
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.to_string()],
            name: name.to_string(),
            op_type: op_type.to_string(),
            attribute,
        });
    }
}

fn float_attribute(name: &str, value: f32) -> AttributeProto {
    AttributeProto {
        name: name.to_string(),
        f: Some(value),
        i: None,
        r#type: proto::ATTRIBUTE_FLOAT,
    }
}

fn int_attribute(name: &str, value: i64) -> AttributeProto {
    AttributeProto {
        name: name.to_string(),
        f: None,
        i: Some(value),
        r#type: proto::ATTRIBUTE_INT,
    }
}

/// A float `[batch, width]` value with a symbolic batch size.
fn batch_value(name: &str, width: usize) -> ValueInfoProto {
    let dim = |value| Dimension { value: Some(value) };
    ValueInfoProto {
        name: name.to_string(),
        r#type: Some(TypeProto {
            value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                elem_type: proto::DATA_TYPE_FLOAT,
                shape: Some(TensorShapeProto {
                    dim: vec![
                        dim(dimension::Value::DimParam(BATCH_DIM.to_string())),
                        dim(dimension::Value::DimValue(width as i64)),
                    ],
                }),
            })),
        }),
        doc_string: String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense(input: usize, output: usize) -> Dense {
        Dense {
            input,
            output,
            weight: vec![0.5; input * output],
            bias: vec![0.0; output],
        }
    }

    fn graph<'a>(layers: &'a [Dense], normalizer: Option<&'a Normalizer>) -> MlpGraph<'a> {
        MlpGraph {
            name: "policy",
            input: "observation",
            output: "action_mean",
            normalizer,
            layers,
            doc: "",
        }
    }

    fn error(graph: &MlpGraph) -> OnnxError {
        match mlp_model(graph, &[]) {
            Ok(_) => panic!("expected an error"),
            Err(e) => e,
        }
    }

    fn normalizer(width: usize) -> Normalizer {
        Normalizer {
            mean: vec![0.0; width],
            inv_std: vec![1.0; width],
            clip: 10.0,
        }
    }

    #[test]
    fn a_valid_graph_writes_bytes_that_decode() {
        let layers = [dense(3, 4), dense(4, 2)];
        let norm = normalizer(3);
        let bytes = mlp_model(&graph(&layers, Some(&norm)), &[("k", "v")]).unwrap();
        let model = ModelProto::decode(bytes.as_slice()).unwrap();
        let graph = model.graph.unwrap();
        let ops: Vec<&str> = graph.node.iter().map(|n| n.op_type.as_str()).collect();
        assert_eq!(ops, ["Sub", "Mul", "Clip", "Gemm", "Tanh", "Gemm"]);
        let names: HashSet<&str> = graph.node.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(names.len(), graph.node.len(), "node names are unique");
        assert_eq!(graph.node[5].output, ["action_mean"]);
    }

    #[test]
    fn no_layers() {
        assert_eq!(error(&graph(&[], None)), OnnxError::NoLayers);
    }

    #[test]
    fn weight_size() {
        let mut layer = dense(3, 4);
        layer.weight.pop();
        assert_eq!(
            error(&graph(&[layer], None)),
            OnnxError::WeightSize {
                layer: 0,
                input: 3,
                output: 4,
                actual: 11
            }
        );
    }

    #[test]
    fn bias_size() {
        let mut layer = dense(4, 2);
        layer.bias.push(0.0);
        assert_eq!(
            error(&graph(&[dense(3, 4), layer], None)),
            OnnxError::BiasSize {
                layer: 1,
                expected: 2,
                actual: 3
            }
        );
    }

    #[test]
    fn layer_chain() {
        assert_eq!(
            error(&graph(&[dense(3, 4), dense(5, 2)], None)),
            OnnxError::LayerChain {
                layer: 1,
                input: 5,
                previous: 4
            }
        );
    }

    #[test]
    fn normalizer_size() {
        let mut norm = normalizer(3);
        norm.inv_std.pop();
        assert_eq!(
            error(&graph(&[dense(3, 2)], Some(&norm))),
            OnnxError::NormalizerSize {
                expected: 3,
                mean: 3,
                inv_std: 2
            }
        );
    }

    #[test]
    fn normalizer_clip() {
        let mut norm = normalizer(3);
        norm.clip = 0.0;
        assert_eq!(
            error(&graph(&[dense(3, 2)], Some(&norm))),
            OnnxError::NormalizerClip { clip: 0.0 }
        );
    }

    #[test]
    fn non_finite_weight_names_layer_and_index() {
        let mut layer = dense(4, 2);
        layer.weight[5] = f32::NAN;
        let err = error(&graph(&[dense(3, 4), layer], None));
        assert!(
            matches!(&err, OnnxError::NonFinite { tensor, index: 5, value }
                if tensor == "layer1.weight" && value.is_nan()),
            "{err:?}"
        );
    }

    #[test]
    fn non_finite_bias_and_normalizer() {
        let mut layer = dense(3, 2);
        layer.bias[1] = f32::INFINITY;
        assert_eq!(
            error(&graph(&[layer], None)),
            OnnxError::NonFinite {
                tensor: "layer0.bias".to_string(),
                index: 1,
                value: f32::INFINITY
            }
        );
        let mut norm = normalizer(3);
        norm.inv_std[2] = f32::NEG_INFINITY;
        assert_eq!(
            error(&graph(&[dense(3, 2)], Some(&norm))),
            OnnxError::NonFinite {
                tensor: "normalizer.inv_std".to_string(),
                index: 2,
                value: f32::NEG_INFINITY
            }
        );
    }

    #[test]
    fn tensor_names_that_collide() {
        let layers = [dense(3, 4), dense(4, 2)];
        let mut clash = graph(&layers, None);
        clash.input = "layer0.weight";
        assert!(
            matches!(error(&clash), OnnxError::TensorName { name, .. } if name == "layer0.weight")
        );
        let mut same = graph(&layers, None);
        same.output = same.input;
        assert!(
            matches!(error(&same), OnnxError::TensorName { name, .. } if name == "observation")
        );
        let mut empty = graph(&layers, None);
        empty.output = "";
        assert!(matches!(error(&empty), OnnxError::TensorName { name, .. } if name.is_empty()));
    }

    #[test]
    fn duplicate_metadata() {
        let layers = [dense(3, 2)];
        assert_eq!(
            mlp_model(&graph(&layers, None), &[("seed", "1"), ("seed", "2")]),
            Err(OnnxError::DuplicateMetadata {
                key: "seed".to_string()
            })
        );
    }

    /// Guards `NORMALIZE_EPSILON` against the private constant in `normalize`: with a zero
    /// variance the epsilon alone sets the scale.
    #[test]
    fn from_running_matches_normalize_at_zero_variance() {
        let mut stats = RunningMeanStd::new(2);
        stats.mean = vec![1.0, -2.0];
        stats.var = vec![0.0, 4.0];
        let norm = Normalizer::from_running(&stats);
        let x = [1.0 + 1e-5, 0.0];
        let expected = stats.normalize(&x);
        for i in 0..2 {
            let z = ((x[i] - norm.mean[i]) * norm.inv_std[i]).clamp(-norm.clip, norm.clip);
            assert!(
                (z - expected[i]).abs() < 1e-3,
                "{i}: {z} vs {}",
                expected[i]
            );
        }
    }
}
