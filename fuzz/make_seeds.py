#!/usr/bin/env python3
"""Seed inputs for every fuzz target, written to fuzz/seeds/<target>/ (not checked in).

Seeds come from tests/bad-input/ (by prefix and extension), from small real files of the
shared data (their first 64 KiB: the fuzzers run with -max_len=65536) and from small
well-formed files made here. Multi-file inputs (an OBJ with its MTL, a detached NRRD
header with its data) are joined into one input with `@@file NAME` lines, the virtual
folder of fuzz/src/folder.rs. Usage: python3 fuzz/make_seeds.py [DATA_DIR]
"""

import gzip
import os
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BAD = os.path.join(ROOT, "tests", "bad-input")
DATA = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("PRISM_DATA", os.path.join(ROOT, "..", "shared", "data"))
OUT = os.path.join(HERE, "seeds")
MAX = 65536


def join(main, others):
    """main file bytes plus (name, bytes) companions, in the virtual-folder format."""
    out = bytearray(main)
    for name, data in others:
        out += b"\n@@file " + name.encode() + b"\n" + data
    return bytes(out)


def named(name, data):
    """An input whose main file has this name (a raw volume's dimensions are in it)."""
    return b"@@file " + name.encode() + b"\n" + data


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data[:MAX] if len(data) > MAX else data)


def read(*parts, limit=MAX):
    p = os.path.join(DATA, *parts)
    if not os.path.isfile(p):
        return None
    with open(p, "rb") as f:
        return f.read(limit)


# --- tests/bad-input, by prefix and extension -------------------------------------------
BY_EXT = {
    "obj": "mesh_obj", "ply": "mesh_ply", "gltf": "mesh_gltf", "glb": "mesh_glb",
    "toml": "scene_toml", "pbrt": "scene_pbrt", "xml": "scene_mitsuba",
    "png": "image", "jpg": "image", "exr": "image", "hdr": "image", "pfm": "image", "tga": "image",
    "raw": "volume_raw", "nrrd": "volume_nrrd", "nhdr": "volume_nrrd", "mhd": "volume_mhd",
    "mha": "volume_mhd", "nii": "volume_nifti", "gz": "volume_nifti", "vtk": "volume_vtk", "dcm": "volume_dicom",
}
for name in sorted(os.listdir(BAD)):
    ext = name.rsplit(".", 1)[-1].lower()
    target = BY_EXT.get(ext)
    if target is None:
        continue
    with open(os.path.join(BAD, name), "rb") as f:
        data = f.read()
    if target == "mesh_obj":
        mtl = os.path.join(BAD, name[:-4] + ".mtl")
        if os.path.isfile(mtl):
            with open(mtl, "rb") as f:
                data = join(data, [(os.path.basename(mtl), f.read())])
    if target == "volume_raw" or ext in ("nhdr", "mha", "gz", "raw"):
        data = named(name[len("volume-"):] if name.startswith("volume-") else name, data)
    put(target, "bad-" + name, data)

# --- small real files ------------------------------------------------------------------
mc = ("meshes", "cornell_box", "mcguire")
for stem in ["CornellBox-Original", "CornellBox-Empty-RG", "CornellBox-Mirror"]:
    obj, mtl = read(*mc, stem + ".obj"), read(*mc, stem + ".mtl")
    if obj and mtl:
        put("mesh_obj", "real-" + stem, join(obj, [(stem + ".mtl", mtl)]))
tiny = ("meshes", "cornell_box", "original_cornell_data_tinyobjloader")
obj, mtl = read(*tiny, "cornell_box.obj"), read(*tiny, "cornell_box.mtl")
if obj and mtl:
    put("mesh_obj", "real-cornell_box", join(obj, [("cornell_box.mtl", mtl)]))
for name in ["Mesh011.ply", "Mesh004.ply"]:
    d = read("scenes", "bitterli_coffee", "pbrt-v4", "models", name)
    if d:
        put("mesh_ply", "real-" + name, d)
gltf = read("meshes", "gltf", "DamagedHelmet", "glTF", "DamagedHelmet.gltf")
if gltf:
    put("mesh_gltf", "real-DamagedHelmet", gltf)
glb = read("meshes", "gltf", "Duck", "Duck.glb")
if glb:
    put("mesh_glb", "real-Duck-64k", glb)
for scene in ["bitterli_cornell_box", "bitterli_coffee", "bitterli_water_caustic", "bitterli_volumetric_caustic"]:
    d = read("scenes", scene, "pbrt-v4", "scene-v4.pbrt")
    if d:
        put("scene_pbrt", "real-" + scene, d)
cbox = ("scenes", "mitsuba3_cbox", "scenes", "cbox")
for name in ["cbox-rgb.xml", "cbox.xml"]:
    d = read(*cbox, name)
    if d:
        frags = [(f"fragments/{f}", read(*cbox, "fragments", f) or b"") for f in ["base.xml", "bsdfs-rgb.xml", "shapes.xml"]]
        put("scene_mitsuba", "real-" + name, join(d, frags))
quarter = ("volumes", "vtk_headsq_quarter")
nhdr = read(*quarter, "quarter.nhdr")
if nhdr:
    # Two slices of the 93 only, with the header's pattern narrowed to them.
    text = nhdr.decode()
    put("volume_nrrd", "real-quarter", named("quarter.nhdr", text.encode()))
mhd = read("volumes", "HeadMRVolume", "HeadMRVolume.mhd")
if mhd:
    put("volume_mhd", "real-HeadMRVolume-header", mhd)
mha = read("volumes", "niivue", "mha.mha")
if mha:
    put("volume_mhd", "real-mha-64k", named("mha.mha", mha))
dcm = read("volumes", "dicom", "CT_small.dcm")
if dcm:
    put("volume_dicom", "real-CT_small", dcm)
vtk = read("volumes", "ironProt.vtk", limit=4096)
if vtk:
    put("volume_vtk", "real-ironProt-4k", vtk)

# --- small well-formed files made here ---------------------------------------------------
vox = bytes(range(64))
put("volume_raw", "cube_4x4x4_uint8", named("cube_4x4x4_uint8.raw", vox))
put("volume_raw", "cube_2x2x2_uint16", named("cube_2x2x2_uint16.raw", vox[:16]))
put("volume_raw", "cube_2x2x2_float32_gz", named("c_2x2x2_float32.raw.gz", gzip.compress(struct.pack("<8f", *range(8)))))
nrrd = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: raw\nspacings: 1 1 2\n\n"
put("volume_nrrd", "attached", nrrd + vox)
put("volume_nrrd", "gzip", nrrd.replace(b"raw\n", b"gzip\n") + gzip.compress(vox))
put("volume_nrrd", "ascii", nrrd.replace(b"raw\n", b"ascii\n") + b" ".join(str(v).encode() for v in vox))
put("volume_nrrd", "detached", join(named("v.nhdr", nrrd.rstrip(b"\n") + b"\ndata file: v.raw\n"), [("v.raw", vox)]))
put("volume_nrrd", "detached-list", join(named("v.nhdr", b"NRRD0004\ntype: short\ndimension: 3\nsizes: 2 2 2\nendian: big\nencoding: raw\ndata file: LIST\na.raw\nb.raw\n"), [("a.raw", vox[:8]), ("b.raw", vox[8:16])]))
put("volume_nrrd", "detached-pattern", join(named("v.nhdr", b"NRRD0004\ntype: float\ndimension: 3\nsizes: 1 2 2\nencoding: raw\ndata file: s.%02d 1 2 1\n"), [("s.01", vox[:8]), ("s.02", vox[8:16])]))
mhd = b"ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementSpacing = 1 1 1\n"
put("volume_mhd", "local", named("v.mha", mhd + b"ElementDataFile = LOCAL\n" + vox))
put("volume_mhd", "compressed", named("v.mha", mhd + b"CompressedData = True\nElementDataFile = LOCAL\n" + zlib.compress(vox)))
put("volume_mhd", "detached", join(named("v.mhd", mhd + b"ElementDataFile = v.raw\n"), [("v.raw", vox)]))
# NIfTI-1: a 348-byte header, 4 bytes of extension flag, then the data at vox_offset 352.
hdr = bytearray(348)
struct.pack_into("<i", hdr, 0, 348)
struct.pack_into("<8h", hdr, 40, 3, 4, 4, 4, 1, 1, 1, 1)
struct.pack_into("<hh", hdr, 70, 2, 8)  # datatype uint8, bitpix 8
struct.pack_into("<8f", hdr, 76, 1, 1, 1, 1, 0, 0, 0, 0)
struct.pack_into("<f", hdr, 108, 352.0)
struct.pack_into("<f", hdr, 112, 1.0)  # scl_slope
hdr[344:348] = b"n+1\0"
nii = bytes(hdr) + b"\0\0\0\0" + vox
put("volume_nifti", "uint8", nii)
put("volume_nifti", "gz", named("v.nii.gz", gzip.compress(nii)))
put("volume_nifti", "pair", join(named("v.nii", bytes(hdr[:344]) + b"ni1\0"), [("v.img", vox)]))
vtk = b"# vtk DataFile Version 3.0\nfuzz\n%s\nDATASET STRUCTURED_POINTS\nDIMENSIONS 4 4 4\nSPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 64\nSCALARS v unsigned_char 1\nLOOKUP_TABLE default\n"
put("volume_vtk", "binary", (vtk % b"BINARY") + vox)
put("volume_vtk", "ascii", (vtk % b"ASCII") + b" ".join(str(v).encode() for v in vox))
put("volume_vtk", "float-big", (vtk % b"BINARY").replace(b"unsigned_char", b"float") + struct.pack(">64f", *range(64)))

# Meshes made here.
put("mesh_obj", "quad-vt-vn", b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/1/1 4/2/1\n")
put("mesh_obj", "texture", join(b"mtllib m.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n", [("m.mtl", b"newmtl a\nKd 1 0 0\nmap_Kd t.pfm\nKe 1 1 1\nNi 1.5\nd 0.5\n"), ("t.pfm", b"PF\n1 1\n-1\n" + struct.pack("<3f", 1, 2, 3))]))
ply_head = b"ply\nformat %s 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
put("mesh_ply", "ascii", (ply_head % b"ascii") + b"0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n")
body = b"".join(struct.pack("<3f3B", *v) for v in [(0, 0, 0, 1, 2, 3), (1, 0, 0, 4, 5, 6), (0, 1, 0, 7, 8, 9)]) + struct.pack("<B3i", 3, 0, 1, 2)
put("mesh_ply", "binary-le", (ply_head % b"binary_little_endian") + body)
put("mesh_ply", "gz", named("m.ply.gz", gzip.compress((ply_head % b"binary_little_endian") + body)))
# A glTF triangle with its buffer beside it, and the same as a GLB.
buf = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<3H", 0, 1, 2) + b"\0\0"
gl = (b'{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0,"translation":[0,0,1]}],'
      b'"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"material":0}]}],'
      b'"materials":[{"pbrMetallicRoughness":{"baseColorFactor":[1,0,0,1]}}],'
      b'"buffers":[{"uri":"b.bin","byteLength":44}],'
      b'"bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],'
      b'"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},'
      b'{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}]}')
put("mesh_gltf", "triangle", join(gl, [("b.bin", buf)]))
j = gl.replace(b'"uri":"b.bin",', b"")
j += b" " * (-len(j) % 4)
glb = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(j) + 8 + len(buf)) + struct.pack("<I4s", len(j), b"JSON") + j + struct.pack("<I4s", len(buf), b"BIN\0") + buf
put("mesh_glb", "triangle", glb)

# Scenes made here.
put("scene_toml", "spheres", b'[camera]\neye = [0, 1, 4]\ntarget = [0, 0, 0]\nfov = 40\nwidth = 32\nheight = 24\n\n[materials.red]\ntype = "diffuse"\ncolor = [0.8, 0.1, 0.1]\n\n[[objects]]\nshape = "sphere"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = "red"\n\n[[lights]]\ntype = "point"\nposition = [2, 2, 2]\nintensity = [10, 10, 10]\n')
put("scene_toml", "mesh", join(b'[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n\n[[objects]]\nshape = "mesh"\nfile = "m.obj"\n', [("m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")]))
put("scene_pbrt", "include", join(b'LookAt 0 0 5 0 0 0 0 1 0\nCamera "perspective" "float fov" [45]\nFilm "rgb" "integer xresolution" [8] "integer yresolution" [8]\nWorldBegin\nInclude "geometry.pbrt"\nAttributeBegin\nMaterial "conductor" "spectrum eta" "metal-Cu-eta" "spectrum k" "metal-Cu-k"\nShape "plymesh" "string filename" "m.ply"\nAttributeEnd\n',
                                  [("geometry.pbrt", b'AreaLightSource "diffuse" "rgb L" [1 1 1]\nShape "trianglemesh" "point3 P" [0 0 0 1 0 0 0 1 0] "integer indices" [0 1 2]\nLightSource "infinite" "rgb L" [0.1 0.1 0.1]\nShape "sphere" "float radius" 0.5\n'),
                                   ("m.ply", (ply_head % b"ascii") + b"0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n")]))
put("scene_mitsuba", "small", b'<scene version="3.0.0"><integrator type="path"><integer name="max_depth" value="4"/></integrator><sensor type="perspective"><float name="fov" value="40"/><transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform><film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor><bsdf type="diffuse" id="w"><rgb name="reflectance" value="0.5"/></bsdf><shape type="sphere"><ref id="w"/></shape><emitter type="constant"><rgb name="radiance" value="1"/></emitter></scene>')

# Images made here: 2 x 2 PFM, Radiance HDR, TGA.
put("image", "pfm", b"PF\n2 2\n-1.0\n" + struct.pack("<12f", *range(12)))
put("image", "pfm-grey", b"Pf\n2 1\n1.0\n" + struct.pack(">2f", 1, 2))
put("image", "hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n" + bytes([128, 64, 32, 129] * 4))
put("image", "tga", struct.pack("<BBBHHBHHHHBB", 0, 0, 2, 0, 0, 0, 0, 0, 2, 2, 24, 0) + bytes(range(12)))
png_rows = b"".join(b"\0" + bytes([x * 60, 0, 255 - x * 60] * 1) for x in range(2))


def png_chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


raw_rows = b"".join(b"\0" + bytes([10 * x + y for x in range(6)]) for y in range(2))
png = b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 2, 0, 0, 0)) + png_chunk(b"IDAT", zlib.compress(raw_rows)) + png_chunk(b"IEND", b"")
put("image", "png", png)
for name in ["Default_emissive.jpg"]:
    d = read("meshes", "gltf", "DamagedHelmet", "glTF", name, limit=1 << 20)
    if d and len(d) <= MAX:
        put("image", "real-" + name, d)

# .npy rays: float32 (N, 8).
def npy(descr, shape, data):
    h = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (descr, shape)
    h += " " * ((64 - (10 + len(h) + 1) % 64) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h.encode() + data


put("npy_rays", "two", npy("<f4", "(2, 8)", struct.pack("<16f", 0, 0, 0, 1, 0, 0, 0, 1e30, 1, 2, 3, 0, 0.6, 0.8, 0.001, 10)))
put("npy_rays", "empty", npy("<f4", "(0, 8)", b""))
put("npy_rays", "hits", npy("<f8", "(1, 2)", struct.pack("<2d", 1.5, 3)))

# Checkpoints for the 4 x 3 render of the fuzz harness (fuzz/src/lib.rs).
header = b'{"identity":{"height":3,"scene":"fuzz","width":4},"passes":2,"spp_done":8}'
films = b"".join(struct.pack("<36f", *([0.5] * 36)) + struct.pack("<12f", *([2.0] * 12)) for _ in range(2))
put("checkpoint", "good", b"PRISMCK1" + struct.pack("<I", len(header)) + header + films)
other = b'{"identity":{"scene":"cornell"},"passes":1,"spp_done":4}'
put("checkpoint", "other-render", b"PRISMCK1" + struct.pack("<I", len(other)) + other + films)

# Viewer messages (crates/view/src/protocol.rs).
for i, m in enumerate([
    b'{"type":"camera","eye":[0,0,5],"target":[0,0,0],"up":[0,1,0],"interactive":true}',
    b'{"type":"settings","method":"path","spp":64,"max_depth":8,"exposure":0.5,"tonemap":"filmic","format":"png","quality":90,"width":320,"height":240}',
    b'{"type":"settings","cull":{"frustum":true,"backface":true,"pvs":false,"hzb":true},"shading":"flat"}',
    b'{"type":"transfer","opacity":[[0,0],[0.5,0.2],[1,1]]}',
    b'{"type":"reset_camera"}',
    b'{"type":"save"}',
]):
    put("view_message", f"msg{i}", m)

# Structure-aware targets start from a few byte strings (arbitrary reads any bytes).
for t in ["scene_pbrt_tokens", "volume_nrrd_header", "volume_mhd_header", "volume_dicom_elements"]:
    for i in range(4):
        put(t, f"random{i}", os.urandom(64 << i))

for t in sorted(os.listdir(OUT)):
    print(f"{t}: {len(os.listdir(os.path.join(OUT, t)))} seeds")
