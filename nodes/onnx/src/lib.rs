//! ONNX model files written from Rust. ONNX is a protobuf (`onnx.proto3`): this encodes the
//! subset a feed-forward network needs - float initializers, nodes with int, ints, float,
//! floats and string attributes, graph inputs and outputs with element type and shape - in
//! the protobuf wire format (varints and length-delimited fields), so no protobuf compiler
//! or Python is involved. ONNX Runtime reads the result (tests in tests/ and the users).

use std::path::Path;

/// ONNX IR version 8 (ONNX 1.10+), read by every ONNX Runtime of the last years.
pub const IR_VERSION: i64 = 8;
/// Default-domain operator set the graphs are written against.
pub const OPSET: i64 = 17;

/// Element types (TensorProto.DataType).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementType {
    Float = 1,
    Int64 = 7,
}

#[derive(Debug, thiserror::Error)]
pub enum OnnxWriteError {
    #[error("initializer {name}: {values} values for shape {dims:?}")]
    InitializerSize {
        name: String,
        values: usize,
        dims: Vec<i64>,
    },
    #[error("writing {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

/// A node attribute.
#[derive(Debug, Clone, PartialEq)]
pub enum Attribute {
    Int(i64),
    Ints(Vec<i64>),
    Float(f32),
    Floats(Vec<f32>),
    String(String),
}

/// One operator application.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub op_type: String,
    pub name: String,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    pub attributes: Vec<(String, Attribute)>,
}

/// A graph input or output: name, element type and shape (`None` = symbolic dimension).
#[derive(Debug, Clone, PartialEq)]
pub struct ValueInfo {
    pub name: String,
    pub element_type: ElementType,
    pub shape: Vec<Option<i64>>,
}

#[derive(Debug, Clone, PartialEq)]
enum TensorData {
    Float(Vec<f32>),
    Int64(Vec<i64>),
}

#[derive(Debug, Clone, PartialEq)]
struct Initializer {
    name: String,
    dims: Vec<i64>,
    data: TensorData,
}

/// A model under construction.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelBuilder {
    graph_name: String,
    producer: String,
    nodes: Vec<Node>,
    initializers: Vec<Initializer>,
    inputs: Vec<ValueInfo>,
    outputs: Vec<ValueInfo>,
    doc: String,
}

impl ModelBuilder {
    pub fn new(graph_name: &str, producer: &str) -> Self {
        Self {
            graph_name: graph_name.into(),
            producer: producer.into(),
            ..Self::default()
        }
    }

    /// Free text stored as the model's doc string (e.g. its manifest).
    pub fn doc(&mut self, text: &str) -> &mut Self {
        self.doc = text.into();
        self
    }

    pub fn input(
        &mut self,
        name: &str,
        element_type: ElementType,
        shape: &[Option<i64>],
    ) -> &mut Self {
        self.inputs.push(ValueInfo {
            name: name.into(),
            element_type,
            shape: shape.to_vec(),
        });
        self
    }

    pub fn output(
        &mut self,
        name: &str,
        element_type: ElementType,
        shape: &[Option<i64>],
    ) -> &mut Self {
        self.outputs.push(ValueInfo {
            name: name.into(),
            element_type,
            shape: shape.to_vec(),
        });
        self
    }

    /// A float constant (weights); `values.len()` must be the product of `dims`.
    pub fn initializer(
        &mut self,
        name: &str,
        dims: &[i64],
        values: Vec<f32>,
    ) -> Result<&mut Self, OnnxWriteError> {
        let expected: i64 = dims.iter().product();
        if usize::try_from(expected).ok() != Some(values.len()) {
            return Err(OnnxWriteError::InitializerSize {
                name: name.into(),
                values: values.len(),
                dims: dims.to_vec(),
            });
        }
        self.initializers.push(Initializer {
            name: name.into(),
            dims: dims.to_vec(),
            data: TensorData::Float(values),
        });
        Ok(self)
    }

    /// An int64 constant (shapes, axes).
    pub fn int64_initializer(&mut self, name: &str, values: Vec<i64>) -> &mut Self {
        self.initializers.push(Initializer {
            name: name.into(),
            dims: vec![values.len() as i64],
            data: TensorData::Int64(values),
        });
        self
    }

    /// Adds a node; its name defaults to `<op>_<index>`.
    pub fn node(
        &mut self,
        op_type: &str,
        inputs: &[&str],
        outputs: &[&str],
        attributes: Vec<(&str, Attribute)>,
    ) -> &mut Self {
        let name = format!("{}_{}", op_type.to_lowercase(), self.nodes.len());
        self.nodes.push(Node {
            op_type: op_type.into(),
            name,
            inputs: inputs.iter().map(|s| (*s).to_owned()).collect(),
            outputs: outputs.iter().map(|s| (*s).to_owned()).collect(),
            attributes: attributes
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect(),
        });
        self
    }

    /// The serialised ModelProto.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut graph = Vec::new();
        for node in &self.nodes {
            message(&mut graph, 1, &encode_node(node));
        }
        string(&mut graph, 2, &self.graph_name);
        for initializer in &self.initializers {
            message(&mut graph, 5, &encode_tensor(initializer));
        }
        for input in &self.inputs {
            message(&mut graph, 11, &encode_value_info(input));
        }
        for output in &self.outputs {
            message(&mut graph, 12, &encode_value_info(output));
        }
        let mut model = Vec::new();
        varint_field(&mut model, 1, IR_VERSION as u64);
        string(&mut model, 2, &self.producer);
        string(&mut model, 3, env!("CARGO_PKG_VERSION"));
        if !self.doc.is_empty() {
            string(&mut model, 6, &self.doc);
        }
        message(&mut model, 7, &graph);
        let mut opset = Vec::new();
        string(&mut opset, 1, "");
        varint_field(&mut opset, 2, OPSET as u64);
        message(&mut model, 8, &opset);
        model
    }

    pub fn save(&self, path: &Path) -> Result<(), OnnxWriteError> {
        std::fs::write(path, self.to_bytes()).map_err(|source| OnnxWriteError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

/// A model whose outputs are fixed tensors whatever its input (still computed from the
/// input, as `mean(input) * 0 + constant`, so runtimes cannot skip it): the test networks
/// that stand in for trained ones with a known answer. `outputs`: name, dims, values.
pub fn constant_output_model(
    name: &str,
    input: &str,
    input_shape: &[Option<i64>],
    outputs: Vec<(&str, Vec<i64>, Vec<f32>)>,
) -> Result<ModelBuilder, OnnxWriteError> {
    let mut model = ModelBuilder::new(name, "manigraph test network (constant outputs)");
    model.input(input, ElementType::Float, input_shape);
    let axes: Vec<i64> = (1..input_shape.len() as i64).collect();
    model
        .initializer("zero", &[1], vec![0.0])?
        .node(
            "ReduceMean",
            &[input],
            &["input_mean"],
            vec![
                ("axes", Attribute::Ints(axes)),
                ("keepdims", Attribute::Int(1)),
            ],
        )
        .node("Mul", &["input_mean", "zero"], &["input_zero"], Vec::new());
    for (output, dims, values) in outputs {
        let constant = format!("{output}_constant");
        model.initializer(&constant, &dims, values)?;
        model.node("Add", &["input_zero", &constant], &[output], Vec::new());
        let shape: Vec<Option<i64>> = dims.iter().map(|&d| Some(d)).collect();
        model.output(output, ElementType::Float, &shape);
    }
    Ok(model)
}

fn varint(out: &mut Vec<u8>, mut value: u64) {
    loop {
        let byte = (value & 0x7F) as u8;
        value >>= 7;
        if value == 0 {
            out.push(byte);
            return;
        }
        out.push(byte | 0x80);
    }
}

fn key(out: &mut Vec<u8>, field: u32, wire_type: u8) {
    varint(out, (u64::from(field) << 3) | u64::from(wire_type));
}

fn varint_field(out: &mut Vec<u8>, field: u32, value: u64) {
    key(out, field, 0);
    varint(out, value);
}

fn bytes(out: &mut Vec<u8>, field: u32, data: &[u8]) {
    key(out, field, 2);
    varint(out, data.len() as u64);
    out.extend_from_slice(data);
}

fn string(out: &mut Vec<u8>, field: u32, text: &str) {
    bytes(out, field, text.as_bytes());
}

fn message(out: &mut Vec<u8>, field: u32, encoded: &[u8]) {
    bytes(out, field, encoded);
}

fn float_field(out: &mut Vec<u8>, field: u32, value: f32) {
    key(out, field, 5);
    out.extend_from_slice(&value.to_le_bytes());
}

/// int64 as a varint (two's complement, 10 bytes when negative, as protobuf does).
fn int64_field(out: &mut Vec<u8>, field: u32, value: i64) {
    varint_field(out, field, value as u64);
}

fn encode_node(node: &Node) -> Vec<u8> {
    let mut out = Vec::new();
    for input in &node.inputs {
        string(&mut out, 1, input);
    }
    for output in &node.outputs {
        string(&mut out, 2, output);
    }
    string(&mut out, 3, &node.name);
    string(&mut out, 4, &node.op_type);
    for (name, attribute) in &node.attributes {
        message(&mut out, 5, &encode_attribute(name, attribute));
    }
    out
}

fn encode_attribute(name: &str, attribute: &Attribute) -> Vec<u8> {
    // AttributeProto.AttributeType: FLOAT 1, INT 2, STRING 3, FLOATS 6, INTS 7.
    let mut out = Vec::new();
    string(&mut out, 1, name);
    let kind = match attribute {
        Attribute::Float(v) => {
            float_field(&mut out, 2, *v);
            1
        }
        Attribute::Int(v) => {
            int64_field(&mut out, 3, *v);
            2
        }
        Attribute::String(s) => {
            string(&mut out, 4, s);
            3
        }
        Attribute::Floats(values) => {
            for v in values {
                float_field(&mut out, 7, *v);
            }
            6
        }
        Attribute::Ints(values) => {
            for v in values {
                int64_field(&mut out, 8, *v);
            }
            7
        }
    };
    varint_field(&mut out, 20, kind);
    out
}

fn encode_tensor(tensor: &Initializer) -> Vec<u8> {
    let mut out = Vec::new();
    for d in &tensor.dims {
        int64_field(&mut out, 1, *d);
    }
    let (kind, raw) = match &tensor.data {
        TensorData::Float(values) => (
            ElementType::Float,
            values
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<u8>>(),
        ),
        TensorData::Int64(values) => (
            ElementType::Int64,
            values
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<u8>>(),
        ),
    };
    varint_field(&mut out, 2, kind as u64);
    string(&mut out, 8, &tensor.name);
    bytes(&mut out, 9, &raw);
    out
}

fn encode_value_info(info: &ValueInfo) -> Vec<u8> {
    let mut shape = Vec::new();
    for dim in &info.shape {
        let mut d = Vec::new();
        match dim {
            Some(v) => int64_field(&mut d, 1, *v),
            None => string(&mut d, 2, "N"),
        }
        message(&mut shape, 1, &d);
    }
    let mut tensor_type = Vec::new();
    varint_field(&mut tensor_type, 1, info.element_type as u64);
    message(&mut tensor_type, 2, &shape);
    let mut type_proto = Vec::new();
    message(&mut type_proto, 1, &tensor_type);
    let mut out = Vec::new();
    string(&mut out, 1, &info.name);
    message(&mut out, 2, &type_proto);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_follow_the_protobuf_encoding() {
        let mut out = Vec::new();
        varint(&mut out, 300);
        assert_eq!(out, [0xAC, 0x02]);
        let mut out = Vec::new();
        int64_field(&mut out, 1, -1);
        assert_eq!(out.len(), 11, "key + 10-byte negative varint");
        let mut out = Vec::new();
        string(&mut out, 2, "ab");
        assert_eq!(out, [0x12, 2, b'a', b'b']);
    }

    #[test]
    fn initializer_sizes_are_checked() {
        let mut model = ModelBuilder::new("g", "test");
        let error = model
            .initializer("w", &[2, 3], vec![0.0; 5])
            .expect_err("5 != 6");
        assert!(
            error
                .to_string()
                .contains("initializer w: 5 values for shape [2, 3]")
        );
    }
}
