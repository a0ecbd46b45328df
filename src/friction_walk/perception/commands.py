"""The perception subcommands of ``friction_walk``: make-dataset, train, evaluate, segment.

``register(subparsers)`` adds them to an argparse subparsers object; each sets ``func`` to a
function of the parsed arguments returning the exit code. Problems raise ``FrictionWalkError``
subclasses, which the CLI prints as one line (exit code 2).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import time
from pathlib import Path

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.paths import DEFAULT_MODEL


class CommandError(FrictionWalkError):
    """A perception command was given unusable options."""


def parse_size(text: str) -> tuple[int, int]:
    """'320x240' -> (320, 240) = (width, height)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x240, got {text!r}") from None
    if w < 32 or h < 32:
        raise argparse.ArgumentTypeError(f"size {w}x{h} is too small for SegNet (>= 32x32)")
    return w, h


def non_negative_int(text: str) -> int:
    """'3' -> 3; a negative or non-integer count is an argparse error (one line)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {n}")
    return n


def file_sha256(path: Path | str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _device(name: str) -> str:
    import torch

    if name == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise CommandError("--device cuda asked for, but torch sees no CUDA device; use --device cpu or auto")
    return name


def _threads(n: int) -> None:
    """CPU threads for torch; 0 keeps torch's default (one per core). On a machine shared with
    other jobs one thread can be faster than two (no OpenMP barrier waits)."""
    import torch

    if n < 0:
        raise CommandError(f"--threads must be >= 0, got {n}")
    if n:
        torch.set_num_threads(n)


# -- make-dataset ------------------------------------------------------------------------------

def cmd_make_dataset(args: argparse.Namespace) -> int:
    """Render a synthetic material dataset in the simulated world (doc/perception.md)."""
    from friction_walk.perception.synthetic import GeneratorConfig, make_dataset

    config = GeneratorConfig(width=args.width, height=args.height, views_per_scene=args.views_per_scene,
                             supersample=args.supersample, robot_view_fraction=args.robot_views)
    t0 = time.perf_counter()
    result = make_dataset(args.out, args.count, args.split, args.seed, config, progress=not args.quiet,
                          workers=args.workers)
    counts = result.pixel_counts
    share = counts / max(1, counts.sum())
    from friction_walk.materials import load_materials

    names = load_materials().names
    print(f"{len(result.names)} {args.split} images ({args.width}x{args.height}, {len(result.scenes)} scenes) in "
          f"{time.perf_counter() - t0:.0f} s -> {result.root}/")
    print("labelled pixels: " + ", ".join(f"{n} {100 * s:.1f}%" for n, s in zip(names, share)))
    return 0


# -- train -------------------------------------------------------------------------------------

def _load_many(dirs: list[str], size: tuple[int, int] | None, unknown: str, progress: bool):
    from friction_walk.perception.dataset import load_dataset

    sets = [load_dataset(d, size, unknown, progress=progress) for d in dirs]
    if size is None and len({s.size for s in sets}) > 1:
        raise CommandError(f"the datasets have different image sizes {[s.size for s in sets]}; pass --size WxH")
    return np.concatenate([s.images for s in sets]), np.concatenate([s.labels for s in sets])


def _initial_model(path: str, names: tuple[str, ...], width: float):
    """The trained model to fine-tune (``--init``), checked against --width-mult and the classes."""
    from friction_walk.perception.segnet import load_checkpoint

    model, meta = load_checkpoint(path, expected_classes=names)
    if meta.width != width:
        raise CommandError(f"--init {path} is a width-{meta.width} SegNet, but --width-mult is {width}")
    return model.float().train()


def _pretrain(args: argparse.Namespace, model, images: np.ndarray, labels: np.ndarray, device: str,
              progress: bool) -> dict:
    """Pretrain the encoder on single-material crops and start the decoder as an upsampler."""
    from friction_walk.perception.encoder_pretraining import PretrainConfig, pretrain_encoder
    from friction_walk.perception.segnet import init_decoder_as_upsampler

    config = PretrainConfig(iterations=args.pretrain_encoder, crop=args.pretrain_crop, batch_size=args.pretrain_batch,
                            lr=args.pretrain_lr, seed=args.seed, bf16=args.bf16, device=device, progress=progress)
    history = pretrain_encoder(model, images, labels, config)
    init_decoder_as_upsampler(model, seed=args.seed)
    summary = history.summary()
    print(f"encoder pretrained: {summary['iterations']} iterations in {summary['seconds']:.0f} s, crop accuracy "
          f"{summary['last_accuracy']:.3f} (last 100 batches)")
    return {**summary, "crop": config.crop, "batch": config.batch_size, "lr": config.lr}


def cmd_train(args: argparse.Namespace) -> int:
    """Train SegNet with SGD (the paper: lr 0.1, momentum 0.9), with checkpoints and resume."""
    import torch

    from friction_walk.materials import load_materials
    from friction_walk.perception.dataset import load_dataset
    from friction_walk.perception.segnet import build_segnet, count_parameters, save_checkpoint
    from friction_walk.perception.trainer import RunConfig, plain_history, train_resumable
    from friction_walk.perception.training import TrainConfig, evaluate_segnet

    if args.iterations < 1 or args.batch < 1:
        raise CommandError("--iterations and --batch must be >= 1")
    _threads(args.threads)
    device = _device(args.device)
    materials = load_materials()
    names = materials.names
    unknown = "ignore" if args.ignore_unknown else "error"
    progress = not args.quiet
    images, labels = _load_many(args.data, args.size, unknown, progress)
    h, w = images.shape[1:3]
    val = None
    if args.val:
        val = load_dataset(args.val, (w, h), unknown, limit=args.val_limit, progress=progress)
    out = Path(args.out)
    checkpoint = Path(args.checkpoint) if args.checkpoint else out.with_name(out.stem + ".ckpt" + out.suffix)
    config = TrainConfig(iterations=args.iterations, batch_size=args.batch, optimizer=args.optimizer, lr=args.lr,
                         momentum=args.momentum, weight_decay=args.weight_decay, class_balancing=args.class_balance,
                         seed=args.seed, device=device, progress=progress)
    metadata = {"data": [str(d) for d in args.data], "n_images": int(images.shape[0]), "size": [int(w), int(h)],
                "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(args).items()
                            if k not in ("func", "command") and isinstance(v, (str, int, float, bool, list, tuple,
                                                                                type(None)))}}
    run = RunConfig(schedule=args.schedule, warmup=args.warmup, flip=not args.no_flip, bf16=args.bf16, crop=args.crop,
                    scale=tuple(args.scale) if args.scale else None, freeze_encoder=args.freeze_encoder,
                    encoder_lr_scale=args.encoder_lr_scale, checkpoint=checkpoint,
                    zero_weight=args.zero_friction_weight,
                    zero_classes=tuple(i for i, m in enumerate(materials) if not m.traversable),
                    checkpoint_every=args.checkpoint_every, class_names=tuple(names), input_size=(int(h), int(w)),
                    metadata=metadata)
    model = build_segnet(len(names), args.width_mult, seed=args.seed)
    if args.init and args.resume:
        raise CommandError("--init and --resume exclude each other (a resume continues its checkpoint's weights)")
    if args.init and args.pretrain_encoder:
        raise CommandError("--init starts from a trained model; --pretrain-encoder is for a fresh one")
    if args.init:
        model = _initial_model(args.init, names, args.width_mult)
    pretraining = None
    if args.pretrain_encoder and args.resume:
        print("--resume: the checkpoint holds the pretrained encoder already; pretraining skipped")
    elif args.pretrain_encoder:
        pretraining = _pretrain(args, model, images, labels, device, progress)

    def validate(iteration: int, m) -> dict:
        if val is None:
            return {}
        metrics = evaluate_segnet(m, val.images, val.labels, names, batch_size=8, device=device)
        return {"val_global": metrics.pixel_accuracy, "val_class_avg": metrics.mean_class_accuracy,
                "val_miou": metrics.mean_iou}

    print(f"training a width-{args.width_mult} SegNet ({count_parameters(model) / 1e6:.2f} M parameters) on "
          f"{images.shape[0]} images at {w}x{h}, {args.iterations} iterations of batch {args.batch} on {device} "
          f"({torch.get_num_threads()} threads); checkpoints -> {checkpoint}")
    history = train_resumable(model, images, labels, config, run, args.resume, validate)
    final = validate(args.iterations, model)
    training = {**metadata, "iterations": history.iterations, "seconds": round(history.seconds, 1),
                "machine": f"{platform.machine()} {platform.processor() or ''} {torch.get_num_threads()} threads".strip(),
                "torch": torch.__version__, "history": plain_history(history), "val": final,
                "class_weights": [round(float(x), 4) for x in history.class_weights],
                **({"encoder_pretraining": pretraining} if pretraining else {})}
    save_checkpoint(out, model, names, (h, w), training, half=not args.fp32)
    print(f"trained {history.iterations} iterations in {history.seconds:.0f} s: last-50 loss "
          f"{np.mean(history.losses[-50:]):.4f}, batch accuracy {np.nanmean(history.accuracies[-50:]):.3f}"
          + (f"; val global {final['val_global']:.4f}, class-average {final['val_class_avg']:.4f}, mIoU "
             f"{final['val_miou']:.4f}" if final else "")
          + f" -> {out} ({out.stat().st_size / 1e6:.1f} MB)")
    return 0


# -- evaluate ----------------------------------------------------------------------------------

def metrics_table(metrics) -> str:
    lines = [f"{'class':<10} {'pixels':>10} {'accuracy':>9} {'IoU':>7}"]
    for n, a, i, c in zip(metrics.class_names, metrics.class_accuracy, metrics.class_iou, metrics.confusion.sum(1)):
        fmt = (lambda v: f"{v:.4f}" if v is not None else "   -  ")
        lines.append(f"{n:<10} {int(c):>10} {fmt(a):>9} {fmt(i):>7}")
    lines.append(f"global accuracy {metrics.pixel_accuracy:.4f}, class-average accuracy "
                 f"{metrics.mean_class_accuracy:.4f}, mIoU {metrics.mean_iou:.4f}")
    return "\n".join(lines)


def evaluate_model(model_path: Path | str, data: Path | str, size: tuple[int, int] | None = None,
                   limit: int | None = None, unknown: str = "error", device: str = "cpu", progress: bool = False,
                   flip_average: bool = True, traversability_eta: float | None = None):
    """(metrics, model, meta, dataset) of a model file on a dataset folder at the model's input
    size (or ``size``); with ``traversability_eta`` also what the planner reads (metrics.traversability)."""
    from friction_walk.materials import load_materials
    from friction_walk.perception.dataset import load_dataset
    from friction_walk.perception.segnet import load_checkpoint
    from friction_walk.perception.training import evaluate_segnet

    names = load_materials().names
    model, meta = load_checkpoint(model_path, device, expected_classes=names)
    if size is None:
        size = (meta.input_size[1], meta.input_size[0])
    ds = load_dataset(data, size, unknown, limit=limit, progress=progress)
    metrics = evaluate_segnet(model, ds.images, ds.labels, names, batch_size=8, device=device,
                              flip_average=flip_average, traversability_eta=traversability_eta)
    return metrics, model, meta, ds


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Global and class-average accuracy, mIoU, per-class table, confusion matrix, a Fig.-3 picture,
    and what the planner reads at --eta: traversable ground read as friction 0, zero-friction
    materials read as friction > 0, the reliability of P(zero-friction material); with
    --fused-calibration also the calibration of the fused friction map on held-out head scans
    (perception/calibration.py fused_map_calibration: Q <= true friction per material, before and
    after fusion)."""
    from friction_walk.perception.figures import plot_confusion, plot_examples, plot_traversability
    from friction_walk.perception.friction import pixel_friction
    from friction_walk.perception.segnet import predict_probabilities

    _threads(args.threads)
    device = _device(args.device)
    t0 = time.perf_counter()
    metrics, model, meta, ds = evaluate_model(args.model, args.data, args.size, args.limit,
                                              "ignore" if args.ignore_unknown else "error", device, not args.quiet,
                                              not args.no_flip_average, args.eta)
    seconds = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    extra = {"model": str(args.model), "model_sha256": file_sha256(args.model), "data": str(args.data),
             "n_images": len(ds), "input_size": list(ds.size), "seconds": round(seconds, 1),
             "flip_average": not args.no_flip_average}
    fused = None
    if args.fused_calibration:
        from friction_walk.perception.calibration import fused_map_calibration, held_out_scenes
        from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams

        t1 = time.perf_counter()
        perception = FrictionPerception(args.model, PerceptionParams(eta=args.eta, device=device,
                                                                     flip_average=not args.no_flip_average))
        fused = fused_map_calibration(held_out_scenes(args.fused_calibration_scenes), eta=args.eta,
                                      camera_size=args.fused_calibration_size, perception=perception)
        extra["fused_map_calibration"] = {**fused, "seconds": round(time.perf_counter() - t1, 1)}
    metrics.write_json(out / "metrics.json", extra)
    plot_confusion(metrics.confusion, metrics.class_names, out / "confusion.png",
                   f"{Path(args.model).name} on {Path(args.data).name}: global {metrics.pixel_accuracy:.3f}, "
                   f"class-average {metrics.mean_class_accuracy:.3f}")
    plot_traversability(metrics.traversability, out / "traversability.png")
    picks = np.unique(np.linspace(0, len(ds) - 1, min(args.examples, len(ds))).round().astype(int))
    preds, quants = [], []
    for i in picks:
        probs = predict_probabilities(model, ds.images[i], device, flip_average=not args.no_flip_average)
        preds.append(probs.argmax(-1))
        quants.append(pixel_friction(probs, args.eta).quantile)
    plot_examples([ds.images[i] for i in picks], preds, quants, out / "examples.png",
                  [ds.labels[i] for i in picks], args.eta)
    print(metrics_table(metrics))
    print(metrics.traversability.table())
    if fused is not None:
        from friction_walk.perception.calibration import fused_calibration_table

        print(fused_calibration_table(fused))
    print(f"{len(ds)} images at {ds.size[0]}x{ds.size[1]} in {seconds:.1f} s -> {out}/metrics.json, confusion.png, "
          f"examples.png, traversability.png")
    return 0


# -- segment -----------------------------------------------------------------------------------

def cmd_segment(args: argparse.Namespace) -> int:
    """Materials and friction quantiles of one image: labels.png, material.png, quantile.png, quantile.npy."""
    import cv2

    from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams

    bgr = cv2.imread(str(args.image), cv2.IMREAD_COLOR)
    if bgr is None:
        raise CommandError(f"cannot read image {args.image} (missing, or not an image file)")
    rgb = np.ascontiguousarray(bgr[:, :, ::-1])
    if not 0.0 < args.eta < 1.0:
        raise CommandError(f"--eta must lie in (0, 1), got {args.eta}")
    perception = FrictionPerception(args.model, PerceptionParams(eta=args.eta, input_size=args.input_size or (0, 0),
                                                                 device=_device(args.device),
                                                                 flip_average=not args.no_flip_average))
    fr = perception.segment(rgb)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ok = (cv2.imwrite(str(out / "labels.png"), fr.labels)
          and cv2.imwrite(str(out / "material.png"), np.ascontiguousarray(fr.material_image(perception.materials)[:, :, ::-1]))
          and cv2.imwrite(str(out / "quantile.png"), fr.quantile_image()))
    if not ok:
        raise CommandError(f"cannot write images to {out}")
    np.save(out / "quantile.npy", fr.friction_quantile.astype(np.float32), allow_pickle=False)
    names = perception.materials.names
    ids, counts = np.unique(fr.labels, return_counts=True)
    seen = ", ".join(f"{names[i]} {100 * c / fr.labels.size:.0f}%" for i, c in sorted(zip(ids, counts),
                                                                                     key=lambda t: -t[1]))
    print(f"{Path(args.image).name} ({rgb.shape[1]}x{rgb.shape[0]}, model at {perception.input_size[0]}x"
          f"{perception.input_size[1]}, {1000 * sum(fr.timings.values()):.0f} ms): {seen} -> {out}/labels.png, "
          f"material.png, quantile.png, quantile.npy")
    return 0


# -- registration ------------------------------------------------------------------------------

def register(subparsers) -> None:
    """Add make-dataset, train, evaluate and segment to an argparse subparsers object."""
    p = subparsers.add_parser("make-dataset", help="render a synthetic material-segmentation dataset",
                              description=cmd_make_dataset.__doc__)
    p.add_argument("--out", required=True, help="new dataset folder")
    p.add_argument("--count", type=int, required=True, help="number of images")
    p.add_argument("--split", required=True, choices=["train", "val", "test"],
                   help="which split's seeds (splits never share scenes or textures)")
    p.add_argument("--width", type=int, default=320, help="image width [px] (default 320)")
    p.add_argument("--height", type=int, default=240, help="image height [px] (default 240)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0): the dataset is a function of its arguments")
    p.add_argument("--views-per-scene", type=int, default=6, help="camera views rendered per scene (default 6)")
    p.add_argument("--supersample", type=int, default=2, help="render at this multiple, then area-average (default 2)")
    p.add_argument("--workers", type=int, default=1, help="parallel rendering processes (same result; default 1)")
    p.add_argument("--robot-views", type=float, default=0.0, metavar="F",
                   help="fraction of views from the head camera of a robot standing in the scene, its body "
                        "unlabelled (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_make_dataset)

    p = subparsers.add_parser("train", help="train SegNet on dataset folders (SGD, checkpoints, resume)",
                              description=cmd_train.__doc__)
    p.add_argument("--data", required=True, nargs="+", help="training dataset folder(s)")
    p.add_argument("--val", default=None, help="validation dataset folder (accuracy at each checkpoint)")
    p.add_argument("--val-limit", type=int, default=None, help="use only the first N validation images")
    p.add_argument("--out", required=True, help="model file to write")
    p.add_argument("--width-mult", type=float, default=0.25, help="SegNet channel multiplier (1.0 = the paper's)")
    p.add_argument("--size", type=parse_size, default=None, help="training size WxH (default: the data's)")
    p.add_argument("--batch", type=int, default=5, help="mini-batch size (default 5, the paper's)")
    p.add_argument("--iterations", type=int, default=1000, help="total iterations (default 1000)")
    p.add_argument("--optimizer", default="sgd", choices=["sgd", "adam"], help="default sgd (the paper)")
    p.add_argument("--lr", type=float, default=0.1, help="learning rate (default 0.1, the paper's)")
    p.add_argument("--momentum", type=float, default=0.9, help="SGD momentum (default 0.9, the paper's)")
    p.add_argument("--weight-decay", type=float, default=5e-4, help="default 5e-4 (SegNet's)")
    p.add_argument("--schedule", default="constant", choices=["constant", "poly"],
                   help="learning rate schedule (default constant, the paper's)")
    p.add_argument("--warmup", type=int, default=0, help="linear warm-up iterations (default 0)")
    p.add_argument("--class-balance", action="store_true", help="median frequency class balancing")
    p.add_argument("--no-flip", action="store_true", help="no random horizontal flips")
    p.add_argument("--crop", type=parse_size, default=None,
                   help="train on random WxH crops (more distinct images per batch for the same compute)")
    p.add_argument("--scale", type=float, nargs=2, default=None, metavar=("MIN", "MAX"),
                   help="zoom each crop by a random factor in [MIN, MAX] (log-uniform; needs --crop): materials "
                        "nearer or farther than in the training views, e.g. a head camera's floor a metre away")
    p.add_argument("--init", default=None, metavar="MODEL",
                   help="start from this model file's weights (fine-tuning, e.g. the shipped model on real data)")
    p.add_argument("--pretrain-encoder", type=int, default=0, metavar="N",
                   help="first train the encoder N iterations to classify single-material crops, and start the "
                        "decoder as an upsampler (SegNet's VGG16 start without ImageNet; default 0: from scratch)")
    p.add_argument("--pretrain-crop", type=int, default=64, help="side of the pretraining crops in px (default 64)")
    p.add_argument("--pretrain-batch", type=int, default=64, help="pretraining batch size (default 64)")
    p.add_argument("--pretrain-lr", type=float, default=1e-3, help="pretraining Adam rate (default 1e-3)")
    p.add_argument("--freeze-encoder", type=int, default=0, metavar="N",
                   help="keep the encoder's weights fixed for the first N iterations (default 0)")
    p.add_argument("--encoder-lr-scale", type=float, default=1.0,
                   help="the encoder's learning rate relative to the decoder's after that (default 1.0)")
    p.add_argument("--bf16", action="store_true",
                   help="bfloat16 autocast with channels_last (about 3x faster on CPUs with AMX; weights stay float32)")
    p.add_argument("--zero-friction-weight", type=float, default=0.0, metavar="W",
                   help="add W x the binary cross-entropy of each pixel's probability mass on the zero-friction "
                        "classes (the planner's Q = 0 event) to the class loss (default 0: the class loss alone)")
    p.add_argument("--seed", type=int, default=0, help="seed of the weights and the batch order (default 0)")
    p.add_argument("--checkpoint", default=None, help="training checkpoint file (default OUT with .ckpt)")
    p.add_argument("--checkpoint-every", type=int, default=500, help="iterations between checkpoints (default 500)")
    p.add_argument("--resume", default=None, help="continue from a training checkpoint (same data and options)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"], help="default: CUDA when present")
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (default 0: one per core)")
    p.add_argument("--fp32", action="store_true", help="store float32 weights (default float16: half the file)")
    p.add_argument("--ignore-unknown", action="store_true", help="raw labels that are no material become 255")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = subparsers.add_parser("evaluate", help="accuracy, mIoU, confusion matrix and example figure of a model",
                              description=cmd_evaluate.__doc__)
    p.add_argument("--model", default=str(DEFAULT_MODEL), help="SegNet checkpoint (default: the shipped model)")
    p.add_argument("--data", required=True, help="dataset folder")
    p.add_argument("--out", default="out/evaluate", help="output folder (default out/evaluate)")
    p.add_argument("--size", type=parse_size, default=None, help="evaluation size WxH (default: the model's)")
    p.add_argument("--limit", type=int, default=None, help="only the first N images")
    p.add_argument("--examples", type=int, default=6, help="rows of the example figure (default 6)")
    p.add_argument("--eta", type=float, default=0.95, help="chance-constraint level of the quantile (default 0.95)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (default 0: one per core)")
    p.add_argument("--ignore-unknown", action="store_true", help="raw labels that are no material become 255")
    p.add_argument("--no-flip-average", action="store_true",
                   help="one forward pass (default: average over the image and its mirror)")
    p.add_argument("--fused-calibration", action="store_true",
                   help="also measure the fused friction map's calibration on held-out head scans (lab with a "
                        "cloth, outdoor puddle): metrics.json 'fused_map_calibration'")
    p.add_argument("--fused-calibration-size", type=parse_size, default=(512, 272), metavar="WxH",
                   help="head camera size of those scans (default 512x272, bringup.launch's camera)")
    p.add_argument("--fused-calibration-scenes", type=non_negative_int, default=0, metavar="N",
                   help="with --fused-calibration: N more held-out lab scans (lab_cloth and lab_wood_ceramic in "
                        "turn, each with its own held-out textures; about 20 s each), and how many of them plan")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_evaluate)

    p = subparsers.add_parser("segment", help="material and friction-quantile images of one picture",
                              description=cmd_segment.__doc__)
    p.add_argument("image", help="RGB image file")
    p.add_argument("--model", default=str(DEFAULT_MODEL), help="SegNet checkpoint (default: the shipped model)")
    p.add_argument("--out", default="out/segment", help="output folder (default out/segment)")
    p.add_argument("--eta", type=float, default=0.95, help="chance-constraint level (default 0.95)")
    p.add_argument("--input-size", type=parse_size, default=None, help="SegNet input WxH (default: the model's)")
    p.add_argument("--no-flip-average", action="store_true",
                   help="one forward pass (default: average over the image and its mirror)")
    p.add_argument("--device", default="cpu", choices=["auto", "cpu", "cuda"])
    p.set_defaults(func=cmd_segment)
