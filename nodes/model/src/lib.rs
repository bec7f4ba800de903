//! The scene-graph network in tch (libtorch), split as pre-process / model / post-process:
//!
//! - pre-process: [`data`] (windows from a dataset), [`batch`] (graphs -> tensors, targets);
//! - model: [`layers`] (edge network, NNConv as message / aggregate / update, pooling),
//!   [`recurrent`], [`network`] (thesis network and our variant), [`loss`], [`mixup`]
//!   (training's mix of the action head's input);
//! - post-process: [`evaluate`], [`held_prior`] (the held-class prior of a class-blind network), [`metrics`], [`bootstrap`], [`plot`], [`reconstruct`] (decoded graphs),
//!   [`smoothing`] (causal smoothing of a stream's predictions);
//! - [`baseline`]: a window as SEC-style event tokens read by logistic regression, no network
//!   (what the network adds is measured against it);
//! - [`train`] (the loop), [`manifest`] (weights + manifest on disk), [`config`] (YAML).
//!
//! This is the only library crate that links libtorch.

pub mod baseline;
pub mod batch;
pub mod bootstrap;
pub mod config;
pub mod cpu;
pub mod data;
pub mod error;
pub mod evaluate;
pub mod held_prior;
pub mod layers;
pub mod loss;
pub mod manifest;
pub mod metrics;
pub mod mixup;
pub mod network;
pub mod plot;
pub mod reconstruct;
pub mod recurrent;
pub mod smoothing;
pub mod train;
pub mod vision;
pub mod vision_train;

pub use tch;
