"""PyTorch's values for the U-Net and AdamW on fixed inputs: the references that
crates/diffusion/tests/unet.rs checks the fused network against (forward, and the gradients of
sum(y * g) for every parameter and input) and crates/nn/tests/nn.rs checks AdamW against, so
that the tests need no torch. Run once, in the U-Net twin's venv (`bash benches/peer/run.sh
unet_train` makes it):

    target/peer/unet_train/bin/python benches/peer/unet_reference.py \\
        crates/diffusion/tests/data/unet_reference.safetensors crates/nn/tests/data/adamw_reference.safetensors

The U-Net file holds the twin of benches/peer/unet_train.py at a small shape (SHAPE), its
weights under our parameter names, and per case (`len16`, `len9`: batch 19, a full chunk of 16
and a partial one) x, k, the global and local features, g, y and the gradients (`<case>.grad.
<name>`); and `anchor.parameters`, the anchor net's parameter count. Computed in float64,
stored as float32. The AdamW file: two parameters' initial values, the gradients of STEPS steps
and the values after each step of `torch.optim.AdamW` (float32, its CPU default), and the
hyper-parameters.
"""

import sys

import numpy as np
import torch

from conv3d_reference import write_safetensors
from unet_train import TemporalUnet

# channels (the state), dim, dim_mults, kernel, groups, global_dim, local_dim
SHAPE = dict(channels=6, dim=8, dim_mults=(1, 2, 3), kernel=5, groups=4, global_dim=4, local_dim=3)
CASES = {"len16": 16, "len9": 9}
BATCH = 19
STEPS = 4
ADAMW = dict(lr=1e-2, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.1)


def our_name(name, levels):
    """The twin's parameter name as subdiff_diffusion::TemporalUnet names it."""
    parts = name.split(".")
    if parts[0] == "time":
        return f"time.{int(parts[1]) // 2}." + ".".join(parts[2:])
    if parts[0] in ("down", "up"):
        level = int(parts[1]) if parts[0] == "down" else levels - 1 - int(parts[1])
        return f"{parts[0]}{level}." + ".".join(parts[2:])
    if parts[0] == "head":
        return ("head.block." if parts[1] == "0" else "head.out.") + ".".join(parts[2:])
    return name


def unet_tensors():
    torch.manual_seed(0)
    net = TemporalUnet(**SHAPE).double()
    levels = len(SHAPE["dim_mults"])
    named = [(our_name(n, levels), p) for n, p in net.named_parameters()]
    tensors = {f"weight.{n}": p.detach().numpy() for n, p in named}
    generator = torch.Generator().manual_seed(1)
    uniform = lambda *shape: (torch.rand(shape, generator=generator, dtype=torch.float64) * 2 - 1)
    for case, length in CASES.items():
        x = uniform(BATCH, SHAPE["channels"], length).requires_grad_()
        global_features = uniform(BATCH, SHAPE["global_dim"]).requires_grad_()
        local = uniform(BATCH, SHAPE["local_dim"], length).requires_grad_()
        k = torch.tensor([float(i * 13 % 100) for i in range(BATCH)], dtype=torch.float64)
        net.zero_grad(set_to_none=True)
        y = net(x, k, global_features, local)
        g = uniform(*y.shape)
        (y * g).sum().backward()
        values = {"x": x, "k": k, "global": global_features, "local": local, "g": g, "y": y,
                  "grad.x": x.grad, "grad.global": global_features.grad, "grad.local": local.grad}
        values.update({f"grad.{n}": p.grad for n, p in named})
        tensors.update({f"{case}.{n}": v.detach().numpy() for n, v in values.items()})
    anchor = sum(p.numel() for p in TemporalUnet().parameters())
    tensors["anchor.parameters"] = np.array([anchor], dtype=np.float64)
    return tensors


def adamw_tensors():
    generator = torch.Generator().manual_seed(2)
    uniform = lambda *shape: torch.rand(shape, generator=generator) * 2 - 1
    params = {"a": uniform(3, 4).requires_grad_(), "b": uniform(5).requires_grad_()}
    tensors = {f"{n}.initial": p.detach().clone().numpy() for n, p in params.items()}
    optimizer = torch.optim.AdamW(params.values(), **ADAMW)
    for step in range(STEPS):
        for name, p in params.items():
            p.grad = uniform(*p.shape) * 10 ** (step - 2)  # gradients of several magnitudes
            tensors[f"{name}.grad{step}"] = p.grad.clone().numpy()
        optimizer.step()
        tensors.update({f"{n}.after{step}": p.detach().clone().numpy() for n, p in params.items()})
    tensors["hyper"] = np.array([ADAMW["lr"], *ADAMW["betas"], ADAMW["eps"], ADAMW["weight_decay"]])
    return tensors


def main():
    for path, tensors in zip(sys.argv[1:3], (unet_tensors(), adamw_tensors())):
        write_safetensors(path, tensors)
        print(f"wrote {path} ({len(tensors)} tensors, torch {torch.__version__})")


if __name__ == "__main__":
    main()
