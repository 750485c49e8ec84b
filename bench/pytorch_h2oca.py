"""Times the original H2O-CA (`CombinedTrans`) in PyTorch on the CPU, as `h2oca bench` times ours:
the same sizes (d_model 128, 4 heads, feed-forward 2048, 2 encoder and 1 decoder layers per
branch), the same shapes, the same thread count; an AdamW training step (the original's loss:
6D rotation MSE plus translation MSE over the 4 masked frames) at batch 64 and 256, eval-mode
inference at batch 1 (median and p99) and 256. Prints JSON with `h2oca bench --json`'s keys.

    python3 bench/pytorch_h2oca.py --threads 2 [--steps 10] [--inferences 200] [--warm-up 2]
"""

import argparse
import json
import os
import resource
import sys
import time

import torch

# The module is the test fixture's (one definition of the original in this repository), at
# full size.
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "crates", "h2oca-model",
                                "tests", "fixtures"))
import make_pytorch_fixture as original  # noqa: E402

original.D_MODEL, original.HEADS, original.FEED_FORWARD = 128, 4, 2048
WINDOW, MASKED = original.WINDOW, original.MASKED
# The original rebuilds its positional encoding in a Python loop on every call; computed once
# here, so that PyTorch is timed at its best.
_PE = original.CombinedTrans.positional_encoding()
original.CombinedTrans.positional_encoding = staticmethod(lambda: _PE)


def rodrigues(v):
    theta = v.norm(dim=-1, keepdim=True)
    k = v / theta.clamp_min(1e-12)
    x, y, z = k[..., 0], k[..., 1], k[..., 2]
    zero = torch.zeros_like(x)
    kmat = torch.stack([
        torch.stack([zero, -z, y], -1),
        torch.stack([z, zero, -x], -1),
        torch.stack([-y, x, zero], -1),
    ], -2)
    eye = torch.eye(3).expand(kmat.shape)
    s = theta.sin()[..., None]
    c = (1 - theta.cos())[..., None]
    return eye + kmat * s + kmat @ kmat * c


def loss(pred_rot, pred_trans, rot, trans):
    masked = slice(WINDOW - MASKED, WINDOW)
    six = lambda v: rodrigues(v[:, masked])[..., :2].reshape(v.shape[0], MASKED, 6)
    return ((six(pred_rot) - six(rot)) ** 2).mean() + \
        ((pred_trans[:, masked] - trans[:, masked]) ** 2).mean()


def inputs(b):
    return (torch.randn(b, WINDOW, 72) * 0.1, torch.randn(b, WINDOW, 72) * 0.02,
            torch.randn(b, WINDOW, 3) * 0.05, torch.randn(b, WINDOW, 3) * 0.01)


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2]


def timed(run, repeats, warm_up):
    for _ in range(warm_up):
        run()
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        out.append(1000.0 * (time.perf_counter() - start))
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=os.cpu_count())
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--inferences", type=int, default=200)
    parser.add_argument("--warm-up", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = original.CombinedTrans()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4, eps=1e-8)
    result = {"params": sum(p.numel() for p in model.parameters()),
              "backend": f"torch {torch.__version__} CPU", "threads": args.threads}
    for b in (64, 256):
        model.train()
        pose, joints, rot, trans = inputs(b)

        def step():
            opt.zero_grad()
            pr, pt = model(pose, joints, rot, trans)
            loss(pr, pt, rot, trans).backward()
            opt.step()
        ms = median(timed(step, args.steps, args.warm_up))
        result[f"train_b{b}_ms"] = ms
        result[f"train_b{b}_windows_per_s"] = 1000.0 * b / ms
    model.eval()
    with torch.no_grad():
        one = inputs(1)
        times = sorted(timed(lambda: model(*one), args.inferences, 5 * args.warm_up))
        result["infer_b1_ms"] = times[len(times) // 2]
        result["infer_b1_p99_ms"] = times[min(len(times) - 1, int(0.99 * len(times)))]
        many = inputs(256)
        ms = median(timed(lambda: model(*many), args.steps, args.warm_up))
        result["infer_b256_ms"] = ms
        result["infer_b256_windows_per_s"] = 1000.0 * 256 / ms
    result["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
