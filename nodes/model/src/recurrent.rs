//! LSTM / GRU layers whose dropout follows the train flag of each call (tch's `nn::LSTM`
//! fixes it at construction), starting from a zero state every batch (the thesis carried
//! the hidden state across batches; we do not).

use tch::{Kind, Tensor, nn};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    Lstm,
    Gru,
}

#[derive(Debug)]
pub struct Recurrent {
    pub(crate) cell: Cell,
    /// Per layer: weight_ih, weight_hh, bias_ih, bias_hh.
    pub(crate) weights: Vec<Tensor>,
    pub(crate) layers: i64,
    pub(crate) hidden: i64,
    dropout: f64,
}

impl Recurrent {
    /// PyTorch's layout and initialisation: per layer `weight_ih_l{k}`, `weight_hh_l{k}`,
    /// `bias_ih_l{k}`, `bias_hh_l{k}`, uniform in +-1/sqrt(hidden).
    pub fn new(
        path: nn::Path,
        cell: Cell,
        input: i64,
        hidden: i64,
        layers: i64,
        dropout: f64,
    ) -> Self {
        let gates = match cell {
            Cell::Lstm => 4,
            Cell::Gru => 3,
        } * hidden;
        let bound = 1.0 / (hidden as f64).sqrt();
        let init = nn::Init::Uniform {
            lo: -bound,
            up: bound,
        };
        let mut weights = Vec::new();
        for k in 0..layers {
            let in_dim = if k == 0 { input } else { hidden };
            weights.push(path.var(&format!("weight_ih_l{k}"), &[gates, in_dim], init));
            weights.push(path.var(&format!("weight_hh_l{k}"), &[gates, hidden], init));
            weights.push(path.var(&format!("bias_ih_l{k}"), &[gates], init));
            weights.push(path.var(&format!("bias_hh_l{k}"), &[gates], init));
        }
        Self {
            cell,
            weights,
            layers,
            hidden,
            dropout,
        }
    }

    /// `[B, T, F]` (batch first) -> the last layer's final hidden state `[B, hidden]`.
    pub fn last_hidden(&self, input: &Tensor, train: bool) -> Tensor {
        let batch = input.size()[0];
        let zeros = Tensor::zeros(
            [self.layers, batch, self.hidden],
            (Kind::Float, input.device()),
        );
        let dropout = if self.layers > 1 { self.dropout } else { 0.0 };
        let weights: Vec<&Tensor> = self.weights.iter().collect();
        let h = match self.cell {
            Cell::Lstm => {
                let (_, h, _) = input.lstm(
                    &[&zeros, &zeros],
                    &weights,
                    true,
                    self.layers,
                    dropout,
                    train,
                    false,
                    true,
                );
                h
            }
            Cell::Gru => {
                let (_, h) = input.gru(
                    &zeros,
                    &weights,
                    true,
                    self.layers,
                    dropout,
                    train,
                    false,
                    true,
                );
                h
            }
        };
        h.select(0, self.layers - 1)
    }
}
