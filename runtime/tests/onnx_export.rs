//! The exported ONNX networks, run by a real ONNX runtime (tract), compute what burn computes:
//! the policy mean and the value, with the observation normaliser folded into the graph, at the
//! symbolic batch sizes a deployment uses (a minibatch and a single observation).

use prost::Message;
use zerobot_runtime::learn::net::{ActorCritic, host, matrix};
use zerobot_runtime::learn::normalize::{OBSERVATION_CLIP, RunningMeanStd};
use zerobot_runtime::learn::train::training_device;
use zerobot_runtime::onnx::proto::tensor_shape_proto::dimension::Value as Dim;
use zerobot_runtime::onnx::proto::{ModelProto, ValueInfoProto, type_proto};
use zerobot_runtime::onnx::{
    BATCH_DIM, Dense, MlpGraph, Normalizer, OPSET_VERSION, dense_layers, mlp_model,
};

const OBSERVATION: usize = 23;
const ACTION: usize = 6;
/// Absolute, per element. The graph normalises in f32 where `RunningMeanStd` works in f64.
const TOLERANCE: f32 = 1e-5;
/// A column whose evaluation values lie far outside the statistics, so that the clip acts.
const FAR_COLUMN: usize = 5;

/// Deterministic observation-like rows: each column has its own offset and spread.
fn rows(count: usize, phase: f32, far_out: bool) -> Vec<Vec<f32>> {
    (0..count)
        .map(|r| {
            (0..OBSERVATION)
                .map(|c| {
                    let offset = (c as f32 - 11.0) * 0.2;
                    let spread = 0.05 + 0.1 * c as f32;
                    let wave = (r as f32 * 0.37 + c as f32 * 1.3 + phase).sin();
                    let far = if far_out && c == FAR_COLUMN {
                        60.0
                    } else {
                        1.5
                    };
                    offset + spread * far * wave
                })
                .collect()
        })
        .collect()
}

fn statistics() -> RunningMeanStd {
    let mut stats = RunningMeanStd::new(OBSERVATION);
    stats.update(&rows(200, 0.0, false));
    stats.update(&rows(50, 0.9, false));
    stats
}

/// tract's output for `rows`, row-major, and its shape. The model keeps its symbolic batch
/// dimension: one optimised plan serves every batch size.
fn run_tract(model_bytes: &[u8], rows: &[Vec<f32>]) -> (Vec<usize>, Vec<f32>) {
    use tract_onnx::prelude::*;
    let plan = tract_onnx::onnx()
        .model_for_read(&mut &model_bytes[..])
        .expect("tract reads the model")
        .into_optimized()
        .expect("tract optimises the model")
        .into_runnable()
        .expect("tract plans the model");
    let flat: Vec<f32> = rows.concat();
    let input = Tensor::from_shape(&[rows.len(), OBSERVATION], &flat).expect("input tensor");
    let outputs = plan.run(tvec!(input.into())).expect("tract runs the model");
    assert_eq!(outputs.len(), 1);
    let values = outputs[0]
        .try_as_plain_ram()
        .and_then(|view| view.as_slice::<f32>().map(<[f32]>::to_vec))
        .expect("f32 output");
    (outputs[0].shape().to_vec(), values)
}

fn assert_close(what: &str, onnx: &[f32], burn: &[f32]) {
    assert_eq!(onnx.len(), burn.len(), "{what}: element count");
    let mut worst = (0usize, 0.0f32);
    for (i, (a, b)) in onnx.iter().zip(burn).enumerate() {
        let error = (a - b).abs();
        // Written this way round so that a NaN fails too.
        assert!(
            error <= TOLERANCE,
            "{what}[{i}]: onnx {a} vs burn {b} (|Δ| = {error:e} > {TOLERANCE:e})"
        );
        if error > worst.1 {
            worst = (i, error);
        }
    }
    eprintln!(
        "{what}: {} elements, max |Δ| {:e} at {}",
        onnx.len(),
        worst.1,
        worst.0
    );
}

fn normalized(stats: &RunningMeanStd, rows: &[Vec<f32>]) -> Vec<f32> {
    rows.iter().flat_map(|row| stats.normalize(row)).collect()
}

fn graph<'a>(
    name: &'a str,
    output: &'a str,
    normalizer: Option<&'a Normalizer>,
    layers: &'a [Dense],
) -> MlpGraph<'a> {
    MlpGraph {
        name,
        input: "observation",
        output,
        normalizer,
        layers,
        doc: "test export",
    }
}

fn network() -> ActorCritic {
    ActorCritic::new(OBSERVATION, ACTION, &[64, 64], -0.5, 7, &training_device())
}

#[test]
fn policy_and_value_match_burn_with_the_normaliser_at_batch_37_and_1() {
    let device = training_device();
    let model = network();
    let stats = statistics();
    let normalizer = Normalizer::from_running(&stats);
    let policy_layers = dense_layers(&model.policy);
    let value_layers = dense_layers(&model.value);
    let policy_onnx = mlp_model(
        &graph("policy", "action_mean", Some(&normalizer), &policy_layers),
        &[],
    )
    .expect("policy exports");
    let value_onnx = mlp_model(
        &graph("value", "value", Some(&normalizer), &value_layers),
        &[],
    )
    .expect("value exports");

    let batch = rows(37, 2.1, true);
    let z = normalized(&stats, &batch);
    // The test only means something if the clip acts on some inputs and not on all.
    let clipped = z.iter().filter(|v| v.abs() == OBSERVATION_CLIP).count();
    assert!(
        clipped >= 20 && clipped < z.len() / 2,
        "clipped {clipped} of {}",
        z.len()
    );

    for rows in [&batch[..], &batch[11..12]] {
        let n = rows.len();
        let z = normalized(&stats, rows);

        let burn_mean = host(
            model
                .policy
                .forward(matrix(z.clone(), n, OBSERVATION, &device)),
        );
        let (shape, onnx_mean) = run_tract(&policy_onnx, rows);
        assert_eq!(shape, [n, ACTION]);
        assert_close(&format!("policy, batch {n}"), &onnx_mean, &burn_mean);

        let burn_value = host(model.values(matrix(z, n, OBSERVATION, &device)));
        let (shape, onnx_value) = run_tract(&value_onnx, rows);
        assert_eq!(shape, [n, 1]);
        assert_close(&format!("value, batch {n}"), &onnx_value, &burn_value);
    }
}

#[test]
fn policy_without_the_normaliser_matches_burn_on_raw_inputs() {
    let device = training_device();
    let model = network();
    let layers = dense_layers(&model.policy);
    let onnx = mlp_model(&graph("policy", "action_mean", None, &layers), &[]).expect("exports");
    let batch = rows(5, 0.3, false);
    let burn = host(
        model
            .policy
            .forward(matrix(batch.concat(), 5, OBSERVATION, &device)),
    );
    let (shape, out) = run_tract(&onnx, &batch);
    assert_eq!(shape, [5, ACTION]);
    assert_close("raw policy", &out, &burn);
}

fn dims(value: &ValueInfoProto) -> Vec<Dim> {
    let Some(type_proto::Value::TensorType(tensor)) =
        value.r#type.as_ref().and_then(|t| t.value.clone())
    else {
        panic!("{} is not a tensor", value.name);
    };
    assert_eq!(tensor.elem_type, 1, "float");
    let shape = tensor.shape.expect("a shape");
    shape
        .dim
        .into_iter()
        .map(|d| d.value.expect("a dim"))
        .collect()
}

#[test]
fn the_file_carries_metadata_names_and_symbolic_batch() {
    let model = network();
    let normalizer = Normalizer::from_running(&statistics());
    let layers = dense_layers(&model.value);
    let metadata = [
        ("zerobot.network", "value"),
        ("zerobot.seed", "7"),
        (
            "zerobot.observation",
            "object position, quaternion [w, x, y, z], …",
        ),
    ];
    let bytes = mlp_model(
        &graph("value", "value", Some(&normalizer), &layers),
        &metadata,
    )
    .expect("exports");
    let decoded = ModelProto::decode(bytes.as_slice()).expect("our own proto decodes it");

    let props: Vec<(&str, &str)> = decoded
        .metadata_props
        .iter()
        .map(|p| (p.key.as_str(), p.value.as_str()))
        .collect();
    assert_eq!(props, metadata);
    assert_eq!(decoded.producer_name, "zerobot");
    assert_eq!(decoded.producer_version, env!("CARGO_PKG_VERSION"));
    assert_eq!(decoded.ir_version, 8);
    assert_eq!(decoded.opset_import.len(), 1);
    assert_eq!(decoded.opset_import[0].version, OPSET_VERSION);
    assert_eq!(decoded.doc_string, "test export");

    let graph = decoded.graph.expect("a graph");
    assert_eq!(graph.name, "value");
    assert_eq!(graph.input.len(), 1);
    assert_eq!(graph.output.len(), 1);
    assert_eq!(graph.input[0].name, "observation");
    assert_eq!(graph.output[0].name, "value");
    let batch = Dim::DimParam(BATCH_DIM.to_string());
    assert_eq!(
        dims(&graph.input[0]),
        [batch.clone(), Dim::DimValue(OBSERVATION as i64)]
    );
    assert_eq!(dims(&graph.output[0]), [batch, Dim::DimValue(1)]);

    // The weights went in as burn holds them: [input, output], row-major, unchanged.
    let weight = graph
        .initializer
        .iter()
        .find(|t| t.name == "layer0.weight")
        .expect("layer0.weight");
    assert_eq!(weight.dims, [OBSERVATION as i64, 64]);
    assert_eq!(weight.float_data, layers[0].weight);
}
