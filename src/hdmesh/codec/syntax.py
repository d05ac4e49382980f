"""The stream's syntax in one place: format version, flags, limits, layer modes and contexts.

Both :mod:`hdmesh.codec.encoder` and :mod:`hdmesh.codec.decoder` import these; docs/stream.md
specifies them (sections 3 to 6).  Changing any value changes the format: bump :data:`VERSION` and
add a golden stream.
"""

from __future__ import annotations

from hdmesh.codec.rangecoder import UIntModel

MAGIC = b"\x89HDM\r\n\x1a\n"
VERSION = (1, 4)
#: layer mode 4 (3D "faces") is format 1.1, mode 6 ("kdbox") 1.3, mode 5 (2D "holes") 1.4; a stream without
#: them is written as 1.0 (readable by 1.0 decoders), or 1.2 with FLAG_LAYER_PARAMS, 1.4 with FLAG_PROVENANCE
MINOR_BY_MODE = {4: 1, 5: 4, 6: 3}
END_TAG = b"HEND"
#: flag bit 0: each layer carries the level's is_boundary flags (else: derived from the loops)
FLAG_BOUNDARY_STORED = 1
#: flag bit 1: the frame is the identity (origin 0, scale 1) and is not written
FLAG_FRAME_IDENTITY = 2
#: flag bit 2 (format 1.2): each layer carries its level's rebuild parameters in binary (3D "alpha3d":
#: the alpha description, :mod:`hdmesh.codec.coders.alpha_params`), so no mesh needs the JSON metadata
FLAG_LAYER_PARAMS = 4
#: the least minor version a stream with FLAG_LAYER_PARAMS is written as
LAYER_PARAMS_MINOR = 2
#: flag bit 3 (format 1.4): the header ends with a provenance record, a short ASCII text (the lean stream's
#: ``meta = {"encoder": "hdmesh X.Y.Z"}``: 13 bytes instead of 43 of zlib'd JSON)
FLAG_PROVENANCE = 8
PROVENANCE_MINOR = 4
MAX_PROVENANCE = 255
#: flag bit 4 (format 1.4): a mask level whose next coarser level also carries a mask codes each flag with
#: that level's flag of the same tetrahedron as a context (docs/stream.md 6.11): about half a finer level's
#: full tetrahedra are the coarser level's, and their flags agree (measured: all but 4 of 526,135 on the
#: Stanford bunny)
FLAG_MASK_PARENT = 16
MASK_PARENT_MINOR = 4
KNOWN_FLAGS = FLAG_BOUNDARY_STORED | FLAG_FRAME_IDENTITY | FLAG_LAYER_PARAMS | FLAG_PROVENANCE | FLAG_MASK_PARENT
#: a layer holds at most this many new nodes per byte of payload (encoders pad; see docs/stream.md)
NODES_PER_BYTE = 64
MAX_NODES = 2**32 - 1
MAX_LEVELS = 4096
MAX_COORD_SPAN = 2**26  # the 2D kernel's range; 3D is bounded by MAX_KEY_BITS (20 bits an axis)
MAX_KEY_BITS = 62  # dim * bits per axis of the Morton keys
MAX_META_BYTES = 64 * 2**20

# is_boundary bit contexts
CTX_BASE, CTX_OLD, CTX_CHILD, CTX_LOOP, CTX_NEW = 0, 1, 3, 5, 6
N_BIT_CTX = 7
# how a layer codes its new interior nodes (the layer's first byte)
MODE_CHILDREN, MODE_TRIANGLES, MODE_MORTON, MODE_KD, MODE_FACES = 0, 1, 2, 3, 4
MODE_NAMES = {MODE_CHILDREN: "children", MODE_TRIANGLES: "triangles", MODE_MORTON: "morton", MODE_KD: "kd",
               MODE_FACES: "faces"}
#: mode 6 (format 1.3): the kd box tree (:mod:`hdmesh.codec.coders.kdaxis`), a set coder like mode 3
MODE_KDBOX = 6
MODE_NAMES[MODE_KDBOX] = "kdbox"
KD_MODES = (MODE_KD, MODE_KDBOX)
#: mode 5 (format 1.4, 2D enhancement layers): mode 1 with the coarse mesh's holes (docs/stream.md 6.13)
MODE_HOLES = 5
MODE_NAMES[MODE_HOLES] = "holes"
#: the modes that code a layer's nodes inside the coarse level's triangles (2D): the decoder needs that
#: level's triangles before the layer, and locates the nodes in them
TRIANGLE_MODES = (MODE_TRIANGLES, MODE_HOLES)


def misc_model() -> UIntModel:
    """The base layer's model of small counts: context 0 the number of loops, 1 the loop lengths."""
    return UIntModel(4)

# decoding limits (docs/stream.md 3.1): keyword options of decode / decode_stream, these the defaults
#: nodes of the decoded levels, by dimension (decoding takes about 0.3 KB a node in 2D, 1 KB in 3D:
#: a 3D stream of 2**21 nodes fits in 32 KiB, 64 nodes a byte, and would need 2 GiB)
DEFAULT_MAX_NODES = {2: 2**23, 3: 2**20}
#: loops of one 2D level
DEFAULT_MAX_LOOPS = 2**16
#: levels whose mesh is built (a layer that adds no node and keeps the info repeats the coarser mesh):
#: their node counts summed may be at most this multiple of the finest decoded level's nodes (or the floor)
MESH_WORK_FACTOR = 64  # the builders make at most 64 levels (mesh2d MAX_AUTO_LEVELS): a legitimate sum stays below
MESH_WORK_FLOOR = 2**16
