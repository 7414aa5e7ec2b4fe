#!/usr/bin/env python3
# Regenerate with `python3 fuzz/seeds/generate.py` (deterministic).
# Seeds for the fuzz targets: small valid glTF documents of the shapes the
# property tests generate (indexed u8/u16/u32, non-indexed, strided, with
# normals, quantised positions, no `scenes`, a node forest), as .gltf with an
# embedded buffer and as GLB; plus the two files that panic gltf 1.4.1 when
# its own readers are given them.
import json, struct, base64, os, shutil
out = os.path.dirname(os.path.abspath(__file__))
def doc(positions, indices=None, itype=5123, normals=False, stride=None, scenes=True,
        quant=False, nodes=1):
    bin_ = b''
    views, accs = [], []
    comp = 5126
    if quant:
        pb = b''.join(struct.pack('<hhhxx', *[int(c * 32767) for c in p]) for p in positions)
        comp = 5122
        views.append({'buffer': 0, 'byteOffset': 0, 'byteLength': len(pb), 'byteStride': 8})
    else:
        st = stride or 12
        pb = b''.join(struct.pack('<fff', *p) + b'\0' * (st - 12) for p in positions)
        v = {'buffer': 0, 'byteOffset': 0, 'byteLength': len(pb)}
        if stride: v['byteStride'] = stride
        views.append(v)
    bin_ += pb
    mn = [min(p[i] for p in positions) for i in range(3)]
    mx = [max(p[i] for p in positions) for i in range(3)]
    a = {'bufferView': 0, 'componentType': comp, 'count': len(positions), 'type': 'VEC3', 'min': mn, 'max': mx}
    if quant:
        a['min'] = [int(c * 32767) for c in mn]; a['max'] = [int(c * 32767) for c in mx]
    accs.append(a)
    attrs = {'POSITION': 0}
    prim = {'attributes': attrs}
    if normals:
        off = len(bin_)
        nb = b''.join(struct.pack('<fff', 0.0, 1.0, 0.0) for _ in positions)
        bin_ += nb
        views.append({'buffer': 0, 'byteOffset': off, 'byteLength': len(nb)})
        accs.append({'bufferView': len(views) - 1, 'componentType': 5126, 'count': len(positions), 'type': 'VEC3'})
        attrs['NORMAL'] = len(accs) - 1
    if indices is not None:
        while len(bin_) % 4: bin_ += b'\0'
        off = len(bin_)
        fmt = {5121: 'B', 5123: 'H', 5125: 'I'}[itype]
        ib = struct.pack('<' + fmt * len(indices), *indices)
        bin_ += ib
        views.append({'buffer': 0, 'byteOffset': off, 'byteLength': len(ib)})
        accs.append({'bufferView': len(views) - 1, 'componentType': itype, 'count': len(indices), 'type': 'SCALAR'})
        prim['indices'] = len(accs) - 1
    while len(bin_) % 4: bin_ += b'\0'
    g = {'asset': {'version': '2.0'}, 'buffers': [{'byteLength': len(bin_)}], 'bufferViews': views,
         'accessors': accs, 'meshes': [{'primitives': [prim]}],
         'nodes': [{'mesh': 0, 'translation': [float(i), 0.0, 0.0]} for i in range(nodes)]}
    if nodes > 1:
        g['nodes'][0]['children'] = list(range(1, nodes))
    if quant:
        g['extensionsUsed'] = ['KHR_mesh_quantization']; g['extensionsRequired'] = ['KHR_mesh_quantization']
    if scenes:
        g['scenes'] = [{'nodes': [0]}]; g['scene'] = 0
    return g, bin_
def gltf_embedded(g, b):
    g = json.loads(json.dumps(g))
    g['buffers'][0]['uri'] = 'data:application/octet-stream;base64,' + base64.b64encode(b).decode()
    return json.dumps(g, separators=(',', ':')).encode()
def glb(g, b):
    j = json.dumps(g, separators=(',', ':')).encode()
    while len(j) % 4: j += b' '
    total = 12 + 8 + len(j) + 8 + len(b)
    return struct.pack('<III', 0x46546C67, 2, total) + struct.pack('<II', len(j), 0x4E4F534A) + j + struct.pack('<II', len(b), 0x004E4942) + b
tri = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
quad = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
shapes = {
    'triangle': doc(tri),
    'quad_u16': doc(quad, [0, 1, 2, 0, 2, 3]),
    'quad_u8': doc(quad, [0, 1, 2, 0, 2, 3], itype=5121),
    'quad_u32_normals': doc(quad, [0, 1, 2, 0, 2, 3], itype=5125, normals=True),
    'strided': doc(tri, stride=16),
    'quantized': doc(quad, [0, 1, 2, 0, 2, 3], quant=True),
    'no_scenes': doc(quad, [0, 1, 2, 0, 2, 3], scenes=False),
    'forest': doc(tri, nodes=4),
}
for name, (g, b) in shapes.items():
    open(f'{out}/gltf_scene/{name}.gltf', 'wb').write(gltf_embedded(g, b))
    open(f'{out}/gltf_scene/{name}.glb', 'wb').write(glb(g, b))
    # gltf_dir: u16 length, the JSON (buffer uri "scene.bin"), then the bin.
    gd = json.loads(json.dumps(g)); gd['buffers'][0]['uri'] = 'scene.bin'
    j = json.dumps(gd, separators=(',', ':')).encode()
    open(f'{out}/gltf_dir/{name}', 'wb').write(struct.pack('<H', len(j)) + j + b)
for f in ['gltf_json_panic.glb', 'gltf_reader_panic.glb']:
    shutil.copy(os.path.join(out, '..', '..', 'tests', 'data', f), f'{out}/gltf_scene/{f}')
# settings: arbitrary bytes; a few seeds of the target's input length range.
import random
random.seed(2012)
for i, n in enumerate([0, 16, 64, 128, 256]):
    open(f'{out}/settings/seed_{i}', 'wb').write(bytes(random.getrandbits(8) for _ in range(n)))
