//! Small MLPs on candle with weights initialised from the run's seeded generator, and a fused
//! Adam step with global-norm clipping and soft target updates done in plain loops over the
//! parameters (see `docs/platform-facts.md`: candle's CPU generator cannot be seeded, and the
//! elementwise optimiser ops are a large share of an update).
//!
//! Every linear layer keeps its bias as the last row of one `[in + 1, out]` matrix and multiplies
//! an input with a column of ones appended, so the bias gradient is part of one gemm.

use candle_core::{DType, Device, Tensor, Var};
use rand::Rng;

use crate::error::LearnError;
use crate::params::AdamParams;

/// One trainable matrix with its host copy (the master weights).
#[derive(Debug)]
pub struct Param {
    /// Name, unique within a network (`"<net>.l<k>"`).
    pub name: String,
    /// Rows × columns.
    pub shape: (usize, usize),
    /// Host copy of the values, row-major; always equal to `var`.
    pub data: Vec<f32>,
    var: Var,
}

impl Param {
    fn new(name: String, shape: (usize, usize), data: Vec<f32>) -> Result<Self, LearnError> {
        let var = Var::from_tensor(&Tensor::from_vec(data.clone(), shape, &Device::Cpu)?)?;
        Ok(Param {
            name,
            shape,
            data,
            var,
        })
    }

    /// Writes `data` into the candle variable.
    fn sync(&self) -> Result<(), LearnError> {
        self.var
            .set(&Tensor::from_slice(&self.data, self.shape, &Device::Cpu)?)?;
        Ok(())
    }

    /// The candle variable.
    pub fn var(&self) -> &Var {
        &self.var
    }

    /// Replaces the values (e.g. from a checkpoint).
    pub fn assign(&mut self, data: &[f32]) -> Result<(), LearnError> {
        if data.len() != self.data.len() {
            return Err(LearnError::Checkpoint(format!(
                "{}: {} values, expected {}",
                self.name,
                data.len(),
                self.data.len()
            )));
        }
        self.data.copy_from_slice(data);
        self.sync()
    }
}

/// Multi-layer perceptron with ReLU between layers and a linear output.
#[derive(Debug)]
pub struct Mlp {
    layers: Vec<Param>,
}

impl Mlp {
    /// Layer sizes `dims = [in, h1, …, out]`; weights and biases `U(±1/√fan_in)` (PyTorch's
    /// `nn.Linear` default) drawn from `rng` in layer order.
    pub fn new(name: &str, dims: &[usize], rng: &mut impl Rng) -> Result<Self, LearnError> {
        let mut layers = Vec::with_capacity(dims.len().saturating_sub(1));
        for (k, w) in dims.windows(2).enumerate() {
            let (fan_in, fan_out) = (w[0], w[1]);
            let bound = 1.0 / (fan_in as f32).sqrt();
            let data: Vec<f32> = (0..(fan_in + 1) * fan_out)
                .map(|_| rng.random_range(-bound..bound))
                .collect();
            layers.push(Param::new(
                format!("{name}.l{k}"),
                (fan_in + 1, fan_out),
                data,
            )?);
        }
        Ok(Mlp { layers })
    }

    /// A single learnable scalar (`forward` of an empty input returns it), e.g. log α.
    pub fn scalar(name: &str, value: f32) -> Result<Self, LearnError> {
        Ok(Mlp {
            layers: vec![Param::new(format!("{name}.l0"), (1, 1), vec![value])?],
        })
    }

    /// A second network with the same values (a target network).
    pub fn duplicate(&self, name: &str) -> Result<Self, LearnError> {
        let layers = self
            .layers
            .iter()
            .enumerate()
            .map(|(k, p)| Param::new(format!("{name}.l{k}"), p.shape, p.data.clone()))
            .collect::<Result<_, _>>()?;
        Ok(Mlp { layers })
    }

    /// `x`: `[B, in]` → `[B, out]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor, LearnError> {
        let n = x.dim(0)?;
        let ones = Tensor::ones((n, 1), DType::F32, &Device::Cpu)?;
        let mut h = x.clone();
        for (k, p) in self.layers.iter().enumerate() {
            h = Tensor::cat(&[&h, &ones], 1)?.matmul(p.var.as_tensor())?;
            if k + 1 < self.layers.len() {
                h = h.relu()?;
            }
        }
        Ok(h)
    }

    /// `x`: `[B, in]` → `[B, out]` on detached weights (no autograd graph).
    pub fn forward_detached(&self, x: &Tensor) -> Result<Tensor, LearnError> {
        Ok(self.forward_cached(x)?.0)
    }

    /// Forward pass that keeps what [`Mlp::backward`] needs: per layer the input with its ones
    /// column and the pre-activation. Built on detached weights (no autograd graph).
    pub fn forward_cached(
        &self,
        x: &Tensor,
    ) -> Result<(Tensor, Vec<(Tensor, Tensor)>), LearnError> {
        let n = x.dim(0)?;
        let ones = Tensor::ones((n, 1), DType::F32, &Device::Cpu)?;
        let mut h = x.clone();
        let mut cache = Vec::with_capacity(self.layers.len());
        for (k, p) in self.layers.iter().enumerate() {
            let input = Tensor::cat(&[&h, &ones], 1)?;
            let z = input.matmul(&p.var.as_tensor().detach())?;
            h = if k + 1 < self.layers.len() {
                z.relu()?
            } else {
                z.clone()
            };
            cache.push((input, z));
        }
        Ok((h, cache))
    }

    /// Gradients of every layer's matrix from the gradient of the output, by the products of
    /// candle's matmul backward (`inputᵀ·grad`, `grad·Wᵀ`) and its ReLU rule (`grad · [z ≥ 0]`),
    /// so equal to candle's autograd — without the input's own gradient, the zero-filled
    /// accumulators and the graph.
    pub fn backward(
        &self,
        cache: &[(Tensor, Tensor)],
        d_out: &Tensor,
    ) -> Result<Vec<Vec<f32>>, LearnError> {
        let mut grads = vec![Vec::new(); self.layers.len()];
        let mut g = d_out.clone();
        for k in (0..self.layers.len()).rev() {
            grads[k] = cache[k]
                .0
                .t()?
                .matmul(&g)?
                .flatten_all()?
                .to_vec1::<f32>()?;
            if k > 0 {
                g = self.back_through(k, cache, &g)?;
            }
        }
        Ok(grads)
    }

    /// The gradient of the input columns `cols` from the gradient of the output (same products
    /// and ReLU rule as [`Mlp::backward`]), computing no weight gradient: what a loss needs
    /// that differentiates through a network it does not train (SAC's actor through the critics).
    pub fn input_grad(
        &self,
        cache: &[(Tensor, Tensor)],
        d_out: &Tensor,
        cols: std::ops::Range<usize>,
    ) -> Result<Tensor, LearnError> {
        let mut g = d_out.clone();
        for k in (1..self.layers.len()).rev() {
            g = self.back_through(k, cache, &g)?;
        }
        let w = self.layers[0]
            .var
            .as_tensor()
            .detach()
            .narrow(0, cols.start, cols.len())?;
        Ok(g.matmul(&w.t()?)?)
    }

    /// From the gradient at layer `k`'s output (pre-activation) to layer `k − 1`'s: `grad·Wᵀ`
    /// without the ones column, times the ReLU rule `[z ≥ 0]`, in one pass.
    fn back_through(
        &self,
        k: usize,
        cache: &[(Tensor, Tensor)],
        g: &Tensor,
    ) -> Result<Tensor, LearnError> {
        let (rows, _) = self.layers[k].shape;
        let w = self.layers[k]
            .var
            .as_tensor()
            .detach()
            .narrow(0, 0, rows - 1)?;
        let d_h = g.matmul(&w.t()?)?;
        Ok(d_h.apply_op2_no_bwd(&cache[k - 1].1, &ReluGrad)?)
    }

    /// Forward pass of one input on the host, without building a graph (acting).
    pub fn forward_host(&self, x: &[f32], scratch: &mut [Vec<f32>; 2]) -> Vec<f32> {
        let [a, b] = scratch;
        a.clear();
        a.extend_from_slice(x);
        for (k, p) in self.layers.iter().enumerate() {
            let (rows, cols) = p.shape;
            b.clear();
            b.extend_from_slice(&p.data[(rows - 1) * cols..]);
            for (i, &xi) in a.iter().enumerate() {
                if xi != 0.0 {
                    let row = &p.data[i * cols..(i + 1) * cols];
                    for (o, &w) in b.iter_mut().zip(row) {
                        *o += xi * w;
                    }
                }
            }
            if k + 1 < self.layers.len() {
                b.iter_mut().for_each(|v| *v = v.max(0.0));
            }
            std::mem::swap(a, b);
        }
        a.clone()
    }

    /// The parameters, in layer order.
    pub fn params(&self) -> &[Param] {
        &self.layers
    }

    /// Mutable parameters, in layer order.
    pub fn params_mut(&mut self) -> &mut [Param] {
        &mut self.layers
    }

    /// `self ← τ·online + (1 − τ)·self`.
    pub fn soft_update(&mut self, online: &Mlp, tau: f32) -> Result<(), LearnError> {
        for (t, o) in self.layers.iter_mut().zip(&online.layers) {
            let (x, y) = (&mut t.data, &o.data);
            pulp::Arch::new()
                .dispatch(|| x.iter_mut().zip(y).for_each(|(x, &y)| *x += tau * (y - *x)));
            t.sync()?;
        }
        Ok(())
    }
}

/// `grad · [z ≥ 0]` elementwise (candle's ReLU backward rule, the mask's 0/1 as a factor so
/// zeros keep candle's signs) in one pass over two contiguous f32 tensors of one shape.
struct ReluGrad;

impl candle_core::CustomOp2 for ReluGrad {
    fn name(&self) -> &'static str {
        "relu-grad"
    }

    fn cpu_fwd(
        &self,
        g: &candle_core::CpuStorage,
        lg: &candle_core::Layout,
        z: &candle_core::CpuStorage,
        lz: &candle_core::Layout,
    ) -> candle_core::Result<(candle_core::CpuStorage, candle_core::Shape)> {
        let (candle_core::CpuStorage::F32(g), candle_core::CpuStorage::F32(z)) = (g, z) else {
            candle_core::bail!("relu-grad: f32 tensors expected")
        };
        let (Some((g0, g1)), Some((z0, z1))) = (lg.contiguous_offsets(), lz.contiguous_offsets())
        else {
            candle_core::bail!("relu-grad: contiguous tensors expected")
        };
        if lg.shape() != lz.shape() {
            candle_core::bail!(
                "relu-grad: shapes {:?} and {:?} differ",
                lg.shape(),
                lz.shape()
            )
        }
        let out = g[g0..g1]
            .iter()
            .zip(&z[z0..z1])
            .map(|(&g, &z)| g * if z >= 0.0 { 1.0 } else { 0.0 })
            .collect();
        Ok((candle_core::CpuStorage::F32(out), lg.shape().clone()))
    }
}

/// Adam over a fixed list of parameters, with global-norm gradient clipping.
#[derive(Debug, Clone)]
pub struct Adam {
    lr: f64,
    p: AdamParams,
    /// Steps taken.
    pub t: u64,
    /// First moments, one per parameter.
    pub m: Vec<Vec<f32>>,
    /// Second moments, one per parameter.
    pub v: Vec<Vec<f32>>,
}

impl Adam {
    /// Zero moments shaped like `params`.
    pub fn new(lr: f64, p: &AdamParams, params: &[Param]) -> Self {
        Adam {
            lr,
            p: p.clone(),
            t: 0,
            m: params.iter().map(|q| vec![0.0; q.data.len()]).collect(),
            v: params.iter().map(|q| vec![0.0; q.data.len()]).collect(),
        }
    }

    /// One step on `params` from the gradients `grads`, each already on the host; the gradient
    /// is scaled so that its global L2 norm is at most `clip`. Returns the norm before clipping.
    pub fn step_host(
        &mut self,
        params: &mut [Param],
        grads: &[Vec<f32>],
        clip: f64,
    ) -> Result<f64, LearnError> {
        let norm = grads
            .iter()
            .flatten()
            .map(|&g| f64::from(g) * f64::from(g))
            .sum::<f64>()
            .sqrt();
        let scale = if norm > clip {
            (clip / (norm + 1e-6)) as f32
        } else {
            1.0
        };
        self.t += 1;
        let t = self.t as i32;
        let (b1, b2) = (self.p.beta1 as f32, self.p.beta2 as f32);
        let bc1 = 1.0 - self.p.beta1.powi(t);
        let bc2 = 1.0 - self.p.beta2.powi(t);
        let step = (self.lr / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let eps = self.p.epsilon as f32;
        let c = AdamConsts {
            scale,
            b1,
            b2,
            step,
            bc2_sqrt,
            eps,
        };
        for (k, (q, g)) in params.iter_mut().zip(grads).enumerate() {
            let (w, m, v) = (&mut q.data, &mut self.m[k], &mut self.v[k]);
            // Compiled for the widest vector unit this CPU has: IEEE operations (sqrt and
            // division are correctly rounded in every width), no contraction, so the same bits.
            pulp::Arch::new().dispatch(|| adam_pass(w, g, m, v, &c));
            q.sync()?;
        }
        Ok(norm)
    }
}

/// The scalars of one Adam step (clip scale, β₁, β₂, bias-corrected step, √(1 − β₂ᵗ), ε).
struct AdamConsts {
    scale: f32,
    b1: f32,
    b2: f32,
    step: f32,
    bc2_sqrt: f32,
    eps: f32,
}

/// `m ← β₁m + (1 − β₁)g`, `v ← β₂v + (1 − β₂)g²`, `w ← w − step·m/(√v/√(1 − β₂ᵗ) + ε)` on the
/// clipped gradient, element by element.
#[inline(always)]
fn adam_pass(w: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], c: &AdamConsts) {
    for (((w, &gi), m), v) in w.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        let gi = gi * c.scale;
        *m = c.b1 * *m + (1.0 - c.b1) * gi;
        *v = c.b2 * *v + (1.0 - c.b2) * gi * gi;
        *w -= c.step * *m / (v.sqrt() / c.bc2_sqrt + c.eps);
    }
}

/// The gradients of `params` from `grads`, on the host (zero where a parameter got none): the
/// tests' reference, candle's autograd, against the hand-written backward passes.
#[cfg(test)]
pub(crate) fn host_grads(
    params: &[Param],
    grads: &candle_core::backprop::GradStore,
) -> Result<Vec<Vec<f32>>, LearnError> {
    params
        .iter()
        .map(|q| match grads.get(q.var.as_tensor()) {
            Some(g) => Ok(g.flatten_all()?.to_vec1::<f32>()?),
            None => Ok(vec![0.0; q.data.len()]),
        })
        .collect()
}

/// The gradient that reached `leaf` (a network output made a leaf for [`Mlp::backward`]).
pub fn leaf_grad(
    grads: &candle_core::backprop::GradStore,
    leaf: &Var,
    what: &str,
) -> Result<Tensor, LearnError> {
    grads.get(leaf.as_tensor()).cloned().ok_or_else(|| {
        LearnError::Candle(candle_core::Error::Msg(format!(
            "no gradient reached the output of {what}"
        )))
    })
}

/// Name of the first parameter of `params` holding a non-finite value, if any.
pub fn first_non_finite(params: &[Param]) -> Option<&str> {
    params
        .iter()
        .find(|p| p.data.iter().any(|v| !v.is_finite()))
        .map(|p| p.name.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn same_seed_same_weights_and_host_forward_matches_candle() {
        let mut r1 = ChaCha8Rng::seed_from_u64(7);
        let mut r2 = ChaCha8Rng::seed_from_u64(7);
        let a = Mlp::new("q", &[5, 8, 3], &mut r1).unwrap();
        let b = Mlp::new("q", &[5, 8, 3], &mut r2).unwrap();
        for (p, q) in a.params().iter().zip(b.params()) {
            assert_eq!(p.data, q.data);
        }
        let x = [0.3f32, -1.0, 0.5, 2.0, 0.0];
        let host = a.forward_host(&x, &mut [Vec::new(), Vec::new()]);
        let dev = a
            .forward(&Tensor::from_slice(&x, (1, 5), &Device::Cpu).unwrap())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        // A third computation, by hand from the host weights.
        let w0 = &a.params()[0].data;
        let w1 = &a.params()[1].data;
        let mut h = [0f32; 8];
        for j in 0..8 {
            h[j] = w0[5 * 8 + j] + (0..5).map(|i| x[i] * w0[i * 8 + j]).sum::<f32>();
            h[j] = h[j].max(0.0);
        }
        for o in 0..3 {
            let y = w1[8 * 3 + o] + (0..8).map(|j| h[j] * w1[j * 3 + o]).sum::<f32>();
            assert!(
                (y - host[o]).abs() < 1e-5 && (y - dev[o]).abs() < 1e-5,
                "{y} {} {}",
                host[o],
                dev[o]
            );
        }
    }

    #[test]
    fn hand_written_backward_equals_candle_autograd() {
        // Loss Σ out ⊙ G has dL/dout = G; candle's backward of the tracked forward is the
        // reference, value for value (the sign of a zero aside, which `==` ignores).
        let mut r = ChaCha8Rng::seed_from_u64(3);
        let net = Mlp::new("q", &[7, 16, 16, 5], &mut r).unwrap();
        let dev = Device::Cpu;
        let x: Vec<f32> = (0..9 * 7).map(|_| r.random_range(-2.0..2.0)).collect();
        let g: Vec<f32> = (0..9 * 5).map(|_| r.random_range(-1.0..1.0)).collect();
        let x = Tensor::from_vec(x, (9, 7), &dev).unwrap();
        let g = Tensor::from_vec(g, (9, 5), &dev).unwrap();
        let reference = (net.forward(&x).unwrap() * &g)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let reference = host_grads(net.params(), &reference).unwrap();
        let (out, cache) = net.forward_cached(&x).unwrap();
        assert_eq!(
            out.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            net.forward(&x)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        );
        let mine = net.backward(&cache, &g).unwrap();
        assert_eq!(mine.len(), 3);
        for (k, (a, b)) in mine.iter().zip(&reference).enumerate() {
            assert_eq!(a.len(), b.len());
            assert!(a.iter().zip(b).all(|(x, y)| x == y), "layer {k} differs");
            assert!(a.iter().any(|&v| v != 0.0), "layer {k} got no gradient");
        }
    }

    #[test]
    fn dispatched_adam_pass_equals_the_baseline_loop_bit_for_bit() {
        let mut r = ChaCha8Rng::seed_from_u64(5);
        let n = 1031;
        let mut draw =
            |lo: f32, hi: f32| (0..n).map(|_| r.random_range(lo..hi)).collect::<Vec<f32>>();
        let (w0, g, m0, v0) = (
            draw(-1.0, 1.0),
            draw(-3.0, 3.0),
            draw(-0.1, 0.1),
            draw(0.0, 0.01),
        );
        let c = AdamConsts {
            scale: 0.37,
            b1: 0.9,
            b2: 0.999,
            step: 3e-4 / 0.271,
            bc2_sqrt: 0.0447,
            eps: 1e-8,
        };
        let (mut w1, mut m1, mut v1) = (w0.clone(), m0.clone(), v0.clone());
        pulp::Arch::new().dispatch(|| adam_pass(&mut w1, &g, &mut m1, &mut v1, &c));
        let (mut w2, mut m2, mut v2) = (w0, m0, v0);
        adam_pass(&mut w2, &g, &mut m2, &mut v2, &c);
        let bits = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&w1), bits(&w2));
        assert_eq!(bits(&m1), bits(&m2));
        assert_eq!(bits(&v1), bits(&v2));
    }

    #[test]
    fn adam_first_step_moves_each_weight_by_lr_against_the_gradient_sign() {
        // With zero moments, Adam's first bias-corrected step is lr·g/(|g| + ε) ≈ lr·sign(g).
        let mut r = ChaCha8Rng::seed_from_u64(1);
        let mut net = Mlp::new("n", &[2, 1], &mut r).unwrap();
        let before = net.params()[0].data.clone();
        let p = AdamParams {
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
        };
        let mut opt = Adam::new(0.01, &p, net.params());
        let g = vec![vec![0.5f32, -0.2, 0.0]];
        let norm = opt.step_host(net.params_mut(), &g, 100.0).unwrap();
        assert!((norm - (0.25f64 + 0.04).sqrt()).abs() < 1e-6);
        let after = &net.params()[0].data;
        assert!((after[0] - (before[0] - 0.01)).abs() < 1e-6);
        assert!((after[1] - (before[1] + 0.01)).abs() < 1e-6);
        assert_eq!(after[2], before[2]);
    }

    #[test]
    fn clipping_bounds_the_step_and_soft_update_interpolates() {
        let mut r = ChaCha8Rng::seed_from_u64(2);
        let mut net = Mlp::new("n", &[1, 1], &mut r).unwrap();
        let mut target = net.duplicate("t").unwrap();
        // SGD-like check through Adam is awkward; check the soft update directly.
        net.params_mut()[0].assign(&[1.0, 3.0]).unwrap();
        target.params_mut()[0].assign(&[0.0, 1.0]).unwrap();
        target.soft_update(&net, 0.25).unwrap();
        assert_eq!(target.params()[0].data, vec![0.25, 1.5]);
        let y = target
            .forward(&Tensor::from_slice(&[2.0f32], (1, 1), &Device::Cpu).unwrap())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert!(
            (y[0] - (0.25 * 2.0 + 1.5)).abs() < 1e-6,
            "variable follows the host copy"
        );
        // A gradient of norm 10 clipped to 1 gives the same first Adam step as the unclipped one
        // (Adam is scale-invariant) but the reported norm is the raw one.
        let p = AdamParams {
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
        };
        let mut opt = Adam::new(0.1, &p, net.params());
        let n = opt
            .step_host(net.params_mut(), &[vec![6.0, 8.0]], 1.0)
            .unwrap();
        assert!((n - 10.0).abs() < 1e-9);
        assert!(
            (opt.m[0][0] - 0.1 * 0.6).abs() < 1e-4 && (opt.m[0][1] - 0.1 * 0.8).abs() < 1e-4,
            "moments see the clipped gradient"
        );
    }
}
