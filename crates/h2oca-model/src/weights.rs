//! Network weights as safetensors under the original's PyTorch key names
//! (`mlp_smpl_pose.layers.0.weight`, `transformer_model_pose.encoder.layers.0.self_attn.in_proj_weight`,
//! ...; reference `original-h2oca.md` §3.1), so a `state_dict` of the original `CombinedTrans`
//! loads as it is and ours loads in PyTorch. Linear weights are stored `[out, in]` as PyTorch
//! does, LayerNorm's `gamma`/`beta` as `weight`/`bias`. Our own files add the network's
//! configuration as metadata; a PyTorch file has none, so its sizes are read off the shapes.

use std::collections::{BTreeSet, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};

use burn::prelude::*;
use burn::store::{
    BurnToPyTorchAdapter, KeyRemapper, ModuleSnapshot, PyTorchToBurnAdapter, SafetensorsStore,
};
use h2oca_data::coords::Encoding;
use h2oca_data::normalise::Normaliser;
use safetensors::SafeTensors;
use serde::{Deserialize, Serialize};

use crate::{Architecture, H2ocaConfig, Network};

/// Metadata key of the network configuration (JSON) in the files we write.
pub const CONFIG_KEY: &str = "h2oca.config";
/// Metadata key of the inputs' preparation (JSON), in the files training writes.
pub const INPUTS_KEY: &str = "h2oca.inputs";

/// How the network's inputs were made in training: the coordinate system of the windows and
/// the normalisation applied to them. A tracker needs both to use the network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    pub encoding: Encoding,
    pub normaliser: Normaliser,
}

#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    #[error(transparent)]
    Io(#[from] h2oca_io::IoError),
    #[error("{path}: not a safetensors file: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Content { path: PathBuf, message: String },
}

fn content(path: &Path, message: impl Into<String>) -> WeightsError {
    WeightsError::Content {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Our field names to PyTorch's: the original wraps each linear layer in `MLP.layers[0]`.
fn to_pytorch_keys() -> KeyRemapper {
    KeyRemapper::new()
        .add_pattern(r"^(mlp_[a-z_]+)\.(weight|bias)$", "$1.layers.0.$2")
        .expect("a valid pattern")
}

fn from_pytorch_keys() -> KeyRemapper {
    KeyRemapper::new()
        .add_pattern(r"^(mlp_[a-z_]+)\.layers\.0\.(weight|bias)$", "$1.$2")
        .expect("a valid pattern")
}

/// The PyTorch key of one of our parameter paths (for messages).
fn pytorch_name(path: &str) -> String {
    let renamed = match path.rsplit_once('.') {
        Some((head, "gamma")) => format!("{head}.weight"),
        Some((head, "beta")) => format!("{head}.bias"),
        _ => path.to_string(),
    };
    match renamed.split_once('.') {
        Some((module, rest)) if module.starts_with("mlp_") && !rest.contains('.') => {
            format!("{module}.layers.0.{rest}")
        }
        _ => renamed,
    }
}

/// Writes `network` to `path` (atomically), PyTorch-named, with its configuration as metadata
/// and, when given, how its inputs are made (so the file is all a tracker needs).
pub fn save(network: &Network, inputs: Option<&Inputs>, path: &Path) -> Result<(), WeightsError> {
    let config = serde_json::to_string(network.config()).expect("a config serialises");
    let mut store = SafetensorsStore::from_bytes(None)
        .skip_enum_variants(true)
        .with_to_adapter(BurnToPyTorchAdapter)
        .remap(to_pytorch_keys())
        .metadata(CONFIG_KEY, config)
        .metadata("h2oca.architecture", network.architecture().name());
    if let Some(inputs) = inputs {
        let json = serde_json::to_string(inputs).expect("statistics serialise");
        store = store.metadata(INPUTS_KEY, json);
    }
    network
        .save_into(&mut store)
        .map_err(|e| content(path, format!("cannot collect the weights: {e}")))?;
    let bytes = store
        .get_bytes()
        .map_err(|e| content(path, format!("cannot serialise the weights: {e}")))?;
    let (header, data) = canonical_header(&bytes).map_err(|message| content(path, message))?;
    Ok(h2oca_io::write_atomic(path, |w| {
        w.write_all(&(header.len() as u64).to_le_bytes())?;
        w.write_all(&header)?;
        w.write_all(data)
    })?)
}

/// The safetensors header of `bytes` rewritten with its keys sorted (the writer's metadata is
/// a hash map, whose order changes from run to run), padded to 8 bytes as the format asks;
/// and the tensor data, unchanged.
fn canonical_header(bytes: &[u8]) -> Result<(Vec<u8>, &[u8]), String> {
    let n = bytes
        .get(..8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
        .ok_or("no header")?;
    let header = bytes.get(8..8 + n).ok_or("a truncated header")?;
    let mut entries: std::collections::BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(header).map_err(|e| e.to_string())?;
    if let Some(meta) = entries.get_mut("__metadata__") {
        let sorted: std::collections::BTreeMap<String, String> =
            serde_json::from_value(meta.take()).map_err(|e| e.to_string())?;
        *meta = serde_json::to_value(sorted).map_err(|e| e.to_string())?;
    }
    let mut out = serde_json::to_vec(&entries).map_err(|e| e.to_string())?;
    while out.len() % 8 != 0 {
        out.push(b' ');
    }
    Ok((out, &bytes[8 + n..]))
}

/// What a weights file holds: the network it is and its configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    pub architecture: Architecture,
    pub config: H2ocaConfig,
    /// Whether the configuration came from our metadata (else from the tensor shapes).
    pub from_metadata: bool,
    /// How the network's inputs were made in training, when the file records it.
    pub inputs: Option<Inputs>,
}

/// Reads the header of a weights file: the architecture from its keys, the configuration from
/// its metadata or, for a PyTorch file, from the shapes (heads, window and mask keep their
/// defaults there: a `state_dict` does not record them).
pub fn describe(path: &Path) -> Result<Description, WeightsError> {
    let bytes = std::fs::read(path).map_err(|e| h2oca_io::IoError::io(path, e))?;
    describe_bytes(path, &bytes)
}

fn describe_bytes(path: &Path, bytes: &[u8]) -> Result<Description, WeightsError> {
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| WeightsError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let shapes: HashMap<String, Vec<usize>> = header
        .tensors()
        .into_iter()
        .map(|(k, info)| (k, info.shape.clone()))
        .collect();
    let architecture = if shapes
        .keys()
        .any(|k| k.starts_with("transformer_model_pose.encoder."))
    {
        Architecture::H2oca
    } else if shapes.contains_key("transformer_model_pose.self_attn.in_proj_weight") {
        Architecture::EncoderOnly
    } else {
        return Err(content(
            path,
            "no `transformer_model_pose.encoder.*` (H2O-CA) or `transformer_model_pose.self_attn.*` \
             (encoder-only) tensors: not a CombinedTrans state_dict",
        ));
    };
    let metadata = header.metadata().as_ref();
    let inputs = match metadata.and_then(|m| m.get(INPUTS_KEY)) {
        Some(json) => Some(
            serde_json::from_str(json)
                .map_err(|e| content(path, format!("metadata `{INPUTS_KEY}`: {e}")))?,
        ),
        None => None,
    };
    let from_shapes = config_from_shapes(path, architecture, &shapes)?;
    let Some(json) = metadata.and_then(|m| m.get(CONFIG_KEY)) else {
        from_shapes
            .validate()
            .map_err(|why| content(path, format!("the tensors' sizes: {why}")))?;
        return Ok(Description {
            architecture,
            config: from_shapes,
            from_metadata: false,
            inputs,
        });
    };
    let config: H2ocaConfig = serde_json::from_str(json)
        .map_err(|e| content(path, format!("metadata `{CONFIG_KEY}`: {e}")))?;
    check_sizes(
        path,
        &format!("metadata `{CONFIG_KEY}`"),
        architecture,
        &config,
        &from_shapes,
    )?;
    Ok(Description {
        architecture,
        config,
        from_metadata: true,
        inputs,
    })
}

/// The metadata's sizes must be those of the tensors in the file, so that a forged
/// configuration cannot make us build (allocate) a network the file does not hold.
fn check_sizes(
    path: &Path,
    source: &str,
    architecture: Architecture,
    config: &H2ocaConfig,
    tensors: &H2ocaConfig,
) -> Result<(), WeightsError> {
    let sizes = |c: &H2ocaConfig| {
        let mut sizes = vec![
            ("d_model", c.d_model),
            ("feed_forward", c.feed_forward),
            ("pose_dim", c.pose_dim),
            ("joint_dim", c.joint_dim),
        ];
        // The encoder-only network has one layer per branch whatever its layer counts say.
        if architecture == Architecture::H2oca {
            sizes.extend([
                ("encoder_layers", c.encoder_layers),
                ("decoder_layers", c.decoder_layers),
            ]);
        }
        sizes
    };
    for ((name, declared), (_, held)) in sizes(config).into_iter().zip(sizes(tensors)) {
        if declared != held {
            return Err(content(
                path,
                format!("{source} says {name} {declared}, the tensors {held}"),
            ));
        }
    }
    config
        .validate()
        .map_err(|why| content(path, format!("{source}: {why}")))?;
    Ok(())
}

/// The sizes a `state_dict`'s tensors imply (heads, window and mask keep their defaults:
/// a `state_dict` does not record them).
fn config_from_shapes(
    path: &Path,
    architecture: Architecture,
    shapes: &HashMap<String, Vec<usize>>,
) -> Result<H2ocaConfig, WeightsError> {
    let shape = |key: &str, rank: usize| -> Result<&[usize], WeightsError> {
        match shapes.get(key) {
            Some(s) if s.len() == rank => Ok(s),
            Some(s) => Err(content(
                path,
                format!(
                    "tensor `{key}` has shape {}, expected {rank} dimensions",
                    h2oca_io::format_shape(s)
                ),
            )),
            None => Err(content(path, format!("tensor `{key}` is missing"))),
        }
    };
    let pose = shape("mlp_smpl_pose.layers.0.weight", 2)?;
    let joints = shape("mlp_smpl_joints.layers.0.weight", 2)?;
    let count = |prefix: &str| {
        shapes
            .keys()
            .filter_map(|k| {
                k.strip_prefix(prefix)?
                    .split('.')
                    .next()?
                    .parse::<usize>()
                    .ok()
            })
            .collect::<BTreeSet<_>>()
            .len()
    };
    let mut config = H2ocaConfig {
        d_model: pose[0],
        pose_dim: pose[1],
        joint_dim: joints[1],
        ..H2ocaConfig::original()
    };
    match architecture {
        Architecture::H2oca => {
            config.feed_forward =
                shape("transformer_model_pose.encoder.layers.0.linear1.weight", 2)?[0];
            config.encoder_layers = count("transformer_model_pose.encoder.layers.");
            config.decoder_layers = count("transformer_model_pose.decoder.layers.");
        }
        Architecture::EncoderOnly => {
            config.feed_forward = shape("transformer_model_pose.linear1.weight", 2)?[0];
        }
    }
    if !config.d_model.is_multiple_of(config.heads) {
        config.heads = 1;
    }
    Ok(config)
}

/// Loads a weights file (ours or a PyTorch `state_dict`) onto `device`. Every tensor of the
/// network must be in the file with its exact shape, and every tensor of the file must be used.
pub fn load(path: &Path, device: &Device) -> Result<(Network, Description), WeightsError> {
    let bytes = std::fs::read(path).map_err(|e| h2oca_io::IoError::io(path, e))?;
    let description = describe_bytes(path, &bytes)?;
    let network = apply(path, bytes, &description, device)?;
    Ok((network, description))
}

/// As [`load`], with the architecture and configuration given (for a PyTorch file whose
/// heads are not 4, say).
pub fn load_with(
    path: &Path,
    architecture: Architecture,
    config: &H2ocaConfig,
    device: &Device,
) -> Result<(Network, Description), WeightsError> {
    let bytes = std::fs::read(path).map_err(|e| h2oca_io::IoError::io(path, e))?;
    let held = describe_bytes(path, &bytes)?;
    check_sizes(
        path,
        "the configuration given",
        architecture,
        config,
        &held.config,
    )?;
    let description = Description {
        architecture,
        config: config.clone(),
        from_metadata: false,
        inputs: None,
    };
    let network = apply(path, bytes, &description, device)?;
    Ok((network, description))
}

fn apply(
    path: &Path,
    bytes: Vec<u8>,
    description: &Description,
    device: &Device,
) -> Result<Network, WeightsError> {
    let mut network = Network::new(description.architecture, &description.config, device);
    let mut store = SafetensorsStore::from_bytes(Some(bytes))
        .skip_enum_variants(true)
        .with_from_adapter(PyTorchToBurnAdapter)
        .remap(from_pytorch_keys())
        .allow_partial(true)
        .validate(true);
    let result = network
        .load_from(&mut store)
        .map_err(|e| content(path, format!("cannot read the weights: {e}")))?;
    let mut problems = Vec::new();
    if !result.errors.is_empty() {
        problems.push(format!(
            "wrong tensors: {}",
            result
                .errors
                .iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("; ")
        ));
    }
    if !result.missing.is_empty() {
        let names: Vec<String> = result
            .missing
            .iter()
            .map(|(p, _)| pytorch_name(p))
            .collect();
        problems.push(format!("missing tensors: {}", names.join(", ")));
    }
    if !result.unused.is_empty() {
        problems.push(format!(
            "tensors the {} network has no place for: {}",
            description.architecture.name(),
            result.unused.join(", ")
        ));
    }
    if !problems.is_empty() {
        return Err(content(
            path,
            format!(
                "does not fit the {} network {:?}: {}",
                description.architecture.name(),
                description.config,
                problems.join("; ")
            ),
        ));
    }
    Ok(network)
}

/// The file a model argument names: a run folder (its `model.safetensors`), a checkpoint
/// folder (its `model.bpk`, read through [`crate::train::Trainer::resume`] by the caller), or a
/// safetensors file itself.
pub enum ModelSource {
    Weights(PathBuf),
    Checkpoint(PathBuf),
}

impl ModelSource {
    pub fn find(path: &Path) -> Result<Self, WeightsError> {
        if path.is_dir() {
            let run_model = path.join("model.safetensors");
            if run_model.is_file() {
                return Ok(Self::Weights(run_model));
            }
            if path.join(crate::checkpoint::STATE_FILE).is_file() {
                return Ok(Self::Checkpoint(path.to_path_buf()));
            }
            return Err(content(
                path,
                "a folder with neither model.safetensors (a run) nor state.json (a checkpoint)",
            ));
        }
        Ok(Self::Weights(path.to_path_buf()))
    }
}
