//! The networks: a Gaussian policy π(s) (an MLP for the mean and a state-independent log
//! standard deviation) and a value V(s) (a second MLP), in burn.
//!
//! Weights are initialised from our own seeded generator (uniform, variance gain²/fan-in; the
//! policy's output layer at gain 0.01 so that the first actions are the flow vector's), never
//! from the backend's RNG: the same seed gives the same network on every backend.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::optim::GradientsParams;
use burn::tensor::activation::tanh;
use burn::tensor::{Device, Tensor, TensorData};

use crate::math::SplitMix64;

/// A tanh MLP.
#[derive(Module, Debug)]
pub struct Mlp {
    pub layers: Vec<Linear>,
}

fn linear(input: usize, output: usize, gain: f64, rng: &mut SplitMix64, device: &Device) -> Linear {
    let bound = gain * (3.0 / input as f64).sqrt();
    let weight: Vec<f32> = (0..input * output)
        .map(|_| rng.uniform(-bound, bound) as f32)
        .collect();
    Linear {
        weight: Param::from_tensor(Tensor::from_data(
            TensorData::new(weight, [input, output]),
            device,
        )),
        bias: Some(Param::from_tensor(Tensor::zeros([output], device))),
    }
}

impl Mlp {
    pub fn new(
        input: usize,
        hidden: &[usize],
        output: usize,
        output_gain: f64,
        rng: &mut SplitMix64,
        device: &Device,
    ) -> Mlp {
        let mut sizes = vec![input];
        sizes.extend_from_slice(hidden);
        let mut layers = Vec::with_capacity(sizes.len());
        for pair in sizes.windows(2) {
            layers.push(linear(pair[0], pair[1], 1.0, rng, device));
        }
        layers.push(linear(
            *sizes.last().unwrap_or(&input),
            output,
            output_gain,
            rng,
            device,
        ));
        Mlp { layers }
    }

    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        let mut x = x;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = tanh(x);
            }
        }
        x
    }

    /// Every parameter's values, flattened in a fixed order (tests compare networks with it).
    pub fn flat_parameters(&self) -> Vec<f32> {
        let mut out = Vec::new();
        self.visit_params(&mut |p| out.extend(p.values()));
        out
    }

    /// A copy with fresh parameter ids and no autodiff history (an optimiser keyed by id never
    /// mistakes it for the original).
    fn detached_copy(&self) -> Mlp {
        self.blend(self, 0.0)
    }

    /// `d·self + (1 − d)·other`, parameter by parameter (the same shapes), detached, with fresh
    /// parameter ids.
    fn blend(&self, other: &Mlp, d: f64) -> Mlp {
        Mlp {
            layers: self
                .layers
                .iter()
                .zip(&other.layers)
                .map(|(a, b)| Linear {
                    weight: mix(&a.weight, &b.weight, d),
                    bias: match (&a.bias, &b.bias) {
                        (Some(x), Some(y)) => Some(mix(x, y, d)),
                        _ => None,
                    },
                })
                .collect(),
        }
    }

    fn visit_params(&self, f: &mut impl FnMut(ParamRef)) {
        for layer in &self.layers {
            f(ParamRef::Matrix(&layer.weight));
            if let Some(bias) = &layer.bias {
                f(ParamRef::Vector(bias));
            }
        }
    }
}

/// `d·a + (1 − d)·b`, detached, as a parameter with a fresh id (the sum is detached too: on the
/// autodiff device only a leaf can be made to require gradients).
fn mix<const D: usize>(a: &Param<Tensor<D>>, b: &Param<Tensor<D>>, d: f64) -> Param<Tensor<D>> {
    Param::from_tensor(
        (a.val().detach().mul_scalar(d) + b.val().detach().mul_scalar(1.0 - d)).detach(),
    )
}

enum ParamRef<'a> {
    Matrix(&'a Param<Tensor<2>>),
    Vector(&'a Param<Tensor<1>>),
}

impl ParamRef<'_> {
    fn values(&self) -> Vec<f32> {
        let data = match self {
            ParamRef::Matrix(p) => p.val().into_data(),
            ParamRef::Vector(p) => p.val().into_data(),
        };
        data.try_to_vec::<f32>().unwrap_or_default()
    }
}

/// The policy and value networks and the policy's log standard deviation; with a selection
/// critic, also the moving average of the value network that scores contact candidates.
#[derive(Module, Debug)]
pub struct ActorCritic {
    pub policy: Mlp,
    pub value: Mlp,
    pub log_std: Param<Tensor<1>>,
    /// The selection critic (`contact_sampler.selection_ema` > 0): an exponential moving
    /// average of `value`'s parameters, which scores the contact candidates in training and at
    /// test time; `None`: `value` scores them (the paper's). Not trained by the loss: it only
    /// follows `value` ([`ActorCritic::follow_value`]).
    pub selection: Option<Mlp>,
}

impl ActorCritic {
    pub fn new(
        observation: usize,
        action: usize,
        hidden: &[usize],
        initial_log_std: f32,
        seed: u64,
        device: &Device,
    ) -> ActorCritic {
        let mut rng = SplitMix64::new(seed ^ 0xAC7_0C21);
        let policy = Mlp::new(observation, hidden, action, 0.01, &mut rng, device);
        let value = Mlp::new(observation, hidden, 1, 1.0, &mut rng, device);
        let log_std = Param::from_tensor(Tensor::from_data(
            TensorData::new(vec![initial_log_std; action], [action]),
            device,
        ));
        ActorCritic {
            policy,
            value,
            log_std,
            selection: None,
        }
    }

    /// The networks with a selection critic that starts as a copy of `value` (with `false`,
    /// without one).
    pub fn with_selection_critic(mut self, enabled: bool) -> ActorCritic {
        self.selection = enabled.then(|| self.value.detached_copy());
        self
    }

    /// Moves the selection critic towards `value`: θ̄ ← `decay`·θ̄ + (1 − `decay`)·θ (after
    /// each update). Nothing without a selection critic.
    pub fn follow_value(&mut self, decay: f64) {
        if let Some(selection) = &self.selection {
            self.selection = Some(selection.blend(&self.value, decay));
        }
    }

    /// V(s) for a batch, `[batch]`.
    pub fn values(&self, observations: Tensor<2>) -> Tensor<1> {
        self.value.forward(observations).squeeze_dim::<1>(1)
    }

    /// The network that scores contact candidates: the selection critic, else `value`.
    pub fn contact_critic(&self) -> &Mlp {
        self.selection.as_ref().unwrap_or(&self.value)
    }

    /// The contact critic's values of a batch of imagined states, `[batch]`.
    pub fn contact_values(&self, observations: Tensor<2>) -> Tensor<1> {
        self.contact_critic()
            .forward(observations)
            .squeeze_dim::<1>(1)
    }

    /// Scales the gradients so that their global L2 norm (over every parameter) is at most
    /// `max_norm`; returns the norm before clipping.
    pub fn clip_global_norm(&self, grads: &mut GradientsParams, max_norm: f32) -> f32 {
        let mut squares = 0.0f64;
        self.visit_params(&mut |p| {
            squares += match p {
                ParamRef::Matrix(p) => grads.get::<2>(p.id).map_or(0.0, |g| {
                    f64::from(g.powi_scalar(2).sum().into_scalar::<f32>())
                }),
                ParamRef::Vector(p) => grads.get::<1>(p.id).map_or(0.0, |g| {
                    f64::from(g.powi_scalar(2).sum().into_scalar::<f32>())
                }),
            };
        });
        let norm = squares.sqrt() as f32;
        if norm.is_finite() && norm > max_norm && max_norm > 0.0 {
            let scale = max_norm / (norm + 1e-6);
            self.visit_params(&mut |p| match p {
                ParamRef::Matrix(p) => {
                    if let Some(g) = grads.remove::<2>(p.id) {
                        grads.register::<2>(p.id, g.mul_scalar(scale));
                    }
                }
                ParamRef::Vector(p) => {
                    if let Some(g) = grads.remove::<1>(p.id) {
                        grads.register::<1>(p.id, g.mul_scalar(scale));
                    }
                }
            });
        }
        norm
    }

    fn visit_params(&self, f: &mut impl FnMut(ParamRef)) {
        self.policy.visit_params(f);
        self.value.visit_params(f);
        f(ParamRef::Vector(&self.log_std));
    }

    /// Every parameter's values (the selection critic's last), flattened in a fixed order
    /// (tests compare networks with it).
    pub fn flat_parameters(&self) -> Vec<f32> {
        let mut out = Vec::new();
        self.visit_params(&mut |p| out.extend(p.values()));
        if let Some(selection) = &self.selection {
            out.extend(selection.flat_parameters());
        }
        out
    }
}

/// A `[rows, cols]` tensor from row-major host data.
pub fn matrix(data: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, [rows, cols]), device)
}

pub fn vector(data: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = data.len();
    Tensor::from_data(TensorData::new(data, [n]), device)
}

/// A tensor's values on the host.
pub fn host<const D: usize>(tensor: Tensor<D>) -> Vec<f32> {
    tensor.into_data().try_to_vec::<f32>().unwrap_or_default()
}
