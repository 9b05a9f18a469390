//! The errors of the glTF importer. Every variant names the file (and where it helps, the glTF
//! object and JSON member) so that a command line can report one self-explanatory line.

use std::path::PathBuf;
use thiserror::Error;

/// Everything that makes a glTF file unloadable.
#[derive(Debug, Error)]
pub enum GltfError {
    /// The file (or a file it references) could not be read.
    #[error("{}: cannot read `{}`: {source}", file.display(), what.display())]
    Io {
        /// The glTF file being loaded.
        file: PathBuf,
        /// The file that could not be read (the glTF itself, or a buffer or image it names).
        what: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },

    /// A buffer or image URI names a file outside the glTF file's folder and its subfolders
    /// (an absolute path, `..` components climbing above it, also percent-encoded as
    /// `%2e%2e`, or a symlink leading out of it), and [`super::GltfOptions::allow_outside_uris`]
    /// is off.
    #[error(
        "{}: URI `{uri}` is outside the glTF file's folder ({reason}); only files in that folder and its subfolders are read unless outside URIs are allowed (glossy: --allow-outside-uris)",
        file.display()
    )]
    OutsideFolder {
        /// The glTF file being loaded.
        file: PathBuf,
        /// The URI as the file spells it (still percent-encoded).
        uri: String,
        /// Why it is outside: absolute, climbing with `..`, or where a symlink leads.
        reason: String,
    },

    /// A binary glTF (.glb) container is malformed: bad magic, version, lengths or chunks.
    #[error("{}: invalid GLB container: {reason}", file.display())]
    Glb {
        /// The glTF file being loaded.
        file: PathBuf,
        /// What is wrong with the container.
        reason: String,
    },

    /// The JSON is not well-formed, or a member has the wrong type or a missing value;
    /// `member` is the JSON path of the offending member (e.g. `nodes[0].mesh`).
    #[error("{}: invalid glTF JSON at `{member}`: {message}", file.display())]
    Json {
        /// The glTF file being loaded.
        file: PathBuf,
        /// JSON path of the member that failed (`.` for the document itself).
        member: String,
        /// serde's description, with line and column where known.
        message: String,
    },

    /// The asset declares a glTF version other than 2.x.
    #[error("{}: glTF version {version:?} is not supported; only glTF 2.x files load", file.display())]
    UnsupportedVersion {
        /// The glTF file being loaded.
        file: PathBuf,
        /// The `asset.version` string.
        version: String,
    },

    /// The file lists an extension in `extensionsRequired` that this importer does not implement.
    #[error("{}: requires the glTF extension {extension}, which glossy does not support", file.display())]
    RequiredExtension {
        /// The glTF file being loaded.
        file: PathBuf,
        /// The extension's name.
        extension: String,
    },

    /// The document breaks glTF's structural rules (dangling indices, missing required
    /// properties, out-of-range values); `problems` lists the JSON paths and what is wrong.
    #[error("{}: invalid glTF: {problems}", file.display())]
    Invalid {
        /// The glTF file being loaded.
        file: PathBuf,
        /// The first problems found, `path: problem`, joined with `; `.
        problems: String,
    },

    /// A buffer cannot be used: unsupported or malformed URI, bad base64, or fewer bytes than
    /// its `byteLength`.
    #[error("{}: buffer {buffer}: {reason}", file.display())]
    Buffer {
        /// The glTF file being loaded.
        file: PathBuf,
        /// Index of the buffer in `buffers`.
        buffer: usize,
        /// What is wrong with it.
        reason: String,
    },

    /// An accessor cannot be read: bad component type for its use, out of its buffer view,
    /// stride too small, bad sparse data.
    #[error("{}: accessor {accessor}: {reason}", file.display())]
    Accessor {
        /// The glTF file being loaded.
        file: PathBuf,
        /// Index of the accessor in `accessors`.
        accessor: usize,
        /// What is wrong with it.
        reason: String,
    },

    /// A base colour image cannot be read or decoded.
    #[error("{}: image {image}: {reason}", file.display())]
    Image {
        /// The glTF file being loaded.
        file: PathBuf,
        /// Index of the image in `images`.
        image: usize,
        /// What is wrong with it.
        reason: String,
    },

    /// The scene asked for (by `scene` in the file or by the caller) does not exist.
    #[error("{}: {reason}", file.display())]
    NoScene {
        /// The glTF file being loaded.
        file: PathBuf,
        /// Which scene was asked for and how many there are.
        reason: String,
    },

    /// The node hierarchy contains a cycle, so it is not a forest of trees.
    #[error("{}: node {node} is its own ancestor (the node hierarchy has a cycle)", file.display())]
    NodeCycle {
        /// The glTF file being loaded.
        file: PathBuf,
        /// A node on the cycle.
        node: usize,
    },

    /// A triangle primitive has no usable triangle at all: every index is past the end of
    /// its vertex attributes.
    #[error(
        "{}: mesh {mesh} primitive {primitive}: all {triangles} triangles use vertex indices past its {vertex_count} vertices",
        file.display()
    )]
    AllIndicesOutOfRange {
        /// The glTF file being loaded.
        file: PathBuf,
        /// Index of the mesh in `meshes`.
        mesh: usize,
        /// Index of the primitive in the mesh.
        primitive: usize,
        /// Triangle count of the primitive.
        triangles: usize,
        /// Vertex count of its attributes.
        vertex_count: usize,
    },

    /// The scene is larger than the configured [`crate::SceneLimits`] allow.
    #[error("{}: {source}", file.display())]
    Limits {
        /// The glTF file being loaded.
        file: PathBuf,
        /// Which limit was exceeded.
        source: crate::LimitError,
    },
}
