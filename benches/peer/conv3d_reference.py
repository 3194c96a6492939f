"""PyTorch's conv3d on fixed inputs: the reference that crates/nn/tests/conv3d.rs checks
subdiff_nn::conv3d against (forward, and the gradients of sum(y * g)), so that the test needs
no torch. Run once, beside the U-Net twin's venv:

    target/peer/unet_train/bin/python benches/peer/conv3d_reference.py \
        crates/nn/tests/data/conv3d_reference.safetensors

Writes a safetensors file (by hand: torch's venv has no safetensors package) holding, per case
`a` and `b`: x, weight, bias, g (the upstream gradient), y, dx, dweight, dbias, and
`<case>.geometry` = (stride, padding). Computed in float64, stored as float32.
"""

import json
import struct
import sys

import numpy as np
import torch

CASES = {
    # name: (x shape, weight shape, stride, padding)
    "a": ((2, 3, 5, 6, 7), (4, 3, 3, 3, 3), 2, 1),
    "b": ((1, 2, 4, 4, 4), (3, 2, 2, 3, 1), 1, 0),
}


def case(seed, x_shape, w_shape, stride, padding):
    generator = torch.Generator().manual_seed(seed)
    uniform = lambda shape: torch.rand(shape, generator=generator, dtype=torch.float64) * 2 - 1
    x = uniform(x_shape).requires_grad_()
    w = (uniform(w_shape) * 0.5).requires_grad_()
    b = (uniform(w_shape[:1]) * 0.5).requires_grad_()
    y = torch.nn.functional.conv3d(x, w, b, stride=stride, padding=padding)
    g = uniform(y.shape)
    (y * g).sum().backward()
    return {"x": x, "weight": w, "bias": b, "g": g, "y": y, "dx": x.grad, "dweight": w.grad,
            "dbias": b.grad}


def write_safetensors(path, tensors):
    header, blobs, offset = {}, [], 0
    for name, array in tensors.items():
        data = np.ascontiguousarray(array, dtype="<f4").tobytes()
        header[name] = {"dtype": "F32", "shape": list(array.shape),
                        "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for blob in blobs:
            f.write(blob)


def main():
    tensors = {}
    for seed, (name, (x_shape, w_shape, stride, padding)) in enumerate(CASES.items()):
        for key, value in case(seed, x_shape, w_shape, stride, padding).items():
            tensors[f"{name}.{key}"] = value.detach().numpy()
        tensors[f"{name}.geometry"] = np.array([stride, padding], dtype=np.float64)
    write_safetensors(sys.argv[1], tensors)
    print(f"wrote {sys.argv[1]} ({len(tensors)} tensors, torch {torch.__version__})")


if __name__ == "__main__":
    main()
