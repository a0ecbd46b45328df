"""SegNet (Badrinarayanan et al. 2015), the paper's material network: a VGG16 encoder (13 conv3x3 +
BN + ReLU in 5 blocks, 2x2 max-pooling that keeps its indices) and a mirrored 13-layer decoder that
max-unpools with those indices, the last decoder conv being the K-class classifier (conv1_1_D of
the original), then a softmax. Width 1.0 is the paper's network; smaller widths scale every
channel count, for CPU speed.

Checkpoints are a dict of tensors and plain values, loaded with ``torch.load(weights_only=True)``
only (DESIGN.md section 3): a model file is data, never code.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from friction_walk.errors import FrictionWalkError

#: VGG16's conv channels per encoder block; the decoder runs them backwards.
VGG16_BLOCKS: tuple[tuple[int, ...], ...] = ((64, 64), (128, 128), (256, 256, 256), (512, 512, 512),
                                             (512, 512, 512))
#: Five 2x2 poolings: inputs are padded to a multiple of this.
SIZE_MULTIPLE = 2 ** len(VGG16_BLOCKS)
#: ImageNet statistics (RGB, on [0, 1]): the normalization VGG16 was designed for.
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
CHECKPOINT_FORMAT = "friction_walk.segnet"
CHECKPOINT_VERSION = 1


class SegNetError(FrictionWalkError):
    """A SegNet cannot be built or run with these arguments."""


class CheckpointError(FrictionWalkError):
    """A model file is missing, corrupt, or not a friction_walk SegNet checkpoint."""


@dataclass(frozen=True)
class SegNetConfig:
    n_classes: int = 14
    width: float = 1.0  # channel multiplier; 1.0 = the paper's SegNet

    def __post_init__(self) -> None:
        if not (isinstance(self.n_classes, int) and self.n_classes >= 2):
            raise SegNetError(f"n_classes must be an integer >= 2, got {self.n_classes!r}")
        if not (isinstance(self.width, (int, float)) and 0.0 < self.width <= 4.0 and math.isfinite(self.width)):
            raise SegNetError(f"width must lie in (0, 4], got {self.width!r} (1.0 is the paper's network)")

    def channels(self, c: int) -> int:
        return max(1, int(round(c * self.width)))


def _conv_bn_relu(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, padding=1, bias=False), nn.BatchNorm2d(c_out),
                         nn.ReLU(inplace=True))


class SegNet(nn.Module):
    """logits = SegNet(x): x (N, 3, H, W) normalized RGB, logits (N, K, H, W). Any H, W work: the
    input is padded (replicated edges) to a multiple of 32 and the logits cropped back."""

    def __init__(self, config: SegNetConfig = SegNetConfig()) -> None:
        super().__init__()
        self.config = config
        ch = [[config.channels(c) for c in block] for block in VGG16_BLOCKS]
        enc, c_in = [], 3
        for block in ch:
            layers = []
            for c in block:
                layers.append(_conv_bn_relu(c_in, c))
                c_in = c
            enc.append(nn.Sequential(*layers))
        self.encoder = nn.ModuleList(enc)
        # decoder block b mirrors encoder block b: same widths backwards, ending at the width that
        # entered block b; the first block's last conv is the classifier instead
        dec = []
        for b in reversed(range(len(ch))):
            widths = list(reversed(ch[b]))
            outs = widths[1:] + [ch[b - 1][-1] if b > 0 else None]
            layers = [_conv_bn_relu(w, o) for w, o in zip(widths, outs) if o is not None]
            dec.append(nn.Sequential(*layers))
        self.decoder = nn.ModuleList(dec)
        self.classifier = nn.Conv2d(ch[0][0], config.n_classes, 3, padding=1)
        self.pool = nn.MaxPool2d(2, 2, return_indices=True)
        self.unpool = nn.MaxUnpool2d(2, 2)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
                if m.bias is not None:
                    nn.init.zeros_(m.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 4 or x.shape[1] != 3:
            raise SegNetError(f"SegNet expects a (N, 3, H, W) batch, got shape {tuple(x.shape)}")
        h, w = x.shape[-2:]
        return self.classifier(self.decode(*self.encode(x)))[..., :h, :w]

    def encode(self, x: torch.Tensor) -> tuple[torch.Tensor, list[tuple[torch.Tensor, torch.Size]]]:
        """The encoder alone: (bottleneck, [(pooling indices, size before pooling)] per block), the
        input padded to a multiple of 32 first."""
        h, w = x.shape[-2:]
        ph, pw = padded_size(h, w)
        if (ph, pw) != (h, w):
            x = F.pad(x, (0, pw - w, 0, ph - h), mode="replicate")
        skips = []
        for block in self.encoder:
            x = block(x)
            size = x.shape[-2:]
            x, idx = self.pool(x)
            skips.append((idx, size))
        return x, skips

    def decode(self, x: torch.Tensor, skips: list[tuple[torch.Tensor, torch.Size]]) -> torch.Tensor:
        """The decoder alone: unpool with each block's indices, then its convs; the features the
        classifier reads (padded size)."""
        for block, (idx, size) in zip(self.decoder, reversed(skips)):
            # autocast would run max-unpooling in float32 (then cast back): a copy of values, it is
            # exact in the input's dtype, and keeping bf16 makes the bf16 forward ~1.6x faster
            with torch.autocast(device_type=x.device.type, enabled=False):
                x = self.unpool(x, idx, output_size=size)
            x = block(x)
        return x

    def conv_layers(self) -> tuple[list[nn.Conv2d], list[nn.Conv2d]]:
        """(encoder convs, decoder convs including the classifier): 13 and 13."""
        enc = [m for m in self.encoder.modules() if isinstance(m, nn.Conv2d)]
        dec = [m for m in self.decoder.modules() if isinstance(m, nn.Conv2d)] + [self.classifier]
        return enc, dec


def padded_size(h: int, w: int) -> tuple[int, int]:
    """The smallest (H, W) >= (h, w) that five 2x2 poolings divide exactly."""
    return (-(-h // SIZE_MULTIPLE) * SIZE_MULTIPLE, -(-w // SIZE_MULTIPLE) * SIZE_MULTIPLE)


def build_segnet(n_classes: int = 14, width: float = 1.0, seed: int | None = None) -> SegNet:
    """A freshly initialized SegNet; with ``seed`` its weights are reproducible (global RNG untouched)."""
    config = SegNetConfig(n_classes=n_classes, width=width)
    if seed is None:
        return SegNet(config)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return SegNet(config)


def init_decoder_as_upsampler(model: SegNet, noise: float = 0.1, seed: int = 0) -> None:
    """Start every decoder conv (not the classifier) as a channel-wise 3x3 mean: output channel o
    averages input channels o, o + C_out, ... over its window, plus ``noise`` times its random
    init. Right after max-unpooling that spreads each feature over its 2x2 block, so before any
    training the decoder carries a pretrained encoder's material features up to the classifier
    as a blurred upsampling (random decoder convs scramble them, and gradients then have to learn
    both the material and the way back up at once); training learns the sharp boundaries."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for conv in (m for m in model.decoder.modules() if isinstance(m, nn.Conv2d)):
            c_out, c_in = conv.weight.shape[:2]
            mean = torch.zeros_like(conv.weight)
            for o in range(c_out):
                sources = range(o, c_in, c_out) if c_in > c_out else (o % c_in,)
                for i in sources:
                    mean[o, i] = 1.0 / 9.0
            std = math.sqrt(2.0 / (c_out * 9))  # kaiming fan_out, as SegNet's own init
            conv.weight.copy_(mean + noise * std * torch.randn(conv.weight.shape, generator=gen))


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


# ------------------------------------------------------------------------------------------------
# inference


def images_to_tensor(images: np.ndarray, device: str | torch.device = "cpu") -> torch.Tensor:
    """uint8 (N, H, W, 3) or (H, W, 3) RGB -> float32 (N, 3, H, W), ImageNet-normalized."""
    a = np.asarray(images)
    if a.ndim == 3:
        a = a[None]
    if a.ndim != 4 or a.shape[-1] != 3 or a.dtype != np.uint8:
        raise SegNetError(f"expected uint8 RGB images (N, H, W, 3) or (H, W, 3), got {a.dtype} {np.shape(images)}")
    x = torch.from_numpy(np.ascontiguousarray(a)).to(device).permute(0, 3, 1, 2).float().div_(255.0)
    mean = torch.tensor(IMAGENET_MEAN, device=x.device).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD, device=x.device).view(1, 3, 1, 1)
    return (x - mean) / std


def predict_logits(model: SegNet, x: torch.Tensor, bf16: bool = False, flip_average: bool = True) -> torch.Tensor:
    """Float32 logits of a normalized batch, in eval mode; bf16 runs the convs in bfloat16 under
    autocast with channels_last (AMX on recent Xeons), then returns to float32. ``flip_average``
    (default) averages the logits of the batch and of its mirror image, mirrored back: a floor
    is the same material mirrored, and on the held-out test split this is worth about a point
    of accuracy (models/README.md). The mirror images go through in the same batch as the images
    (one forward of twice the batch: ~10 % less time than two on a 2-core CPU). A model from
    ``inference_net`` runs channels_last too."""
    was_training = model.training
    model.eval()
    try:
        with torch.inference_mode():
            if bf16 or getattr(model, "channels_last", False):
                if not getattr(model, "channels_last", False):  # an inference_net already is (and may be shared)
                    model.to(memory_format=torch.channels_last)
                x = x.contiguous(memory_format=torch.channels_last)
            with torch.autocast(device_type=x.device.type, dtype=torch.bfloat16, enabled=bf16):
                if flip_average:
                    n = x.shape[0]
                    both = model(torch.cat([x, x.flip(-1)])).float()
                    return 0.5 * (both[:n] + both[n:].flip(-1))
                return model(x).float()
    finally:
        model.train(was_training)


def inference_net(model: SegNet) -> SegNet:
    """A copy of ``model`` for inference only: each batch norm folded into the conv before it (its
    eval-mode affine map applied to the conv's weights, computed in float64) and the weights
    channels_last. Why: on a 2-core CPU the folded net runs the 160x120 model with the mirror
    average in ~42 ms instead of ~50 ms (two threads, same minutes), the node's largest cost per
    frame. The logits differ from the model's by float rounding, which can flip a max-pooling
    choice between near-equal values: on the CI subset 1 image in 16 moved 5 % of its pixels by up
    to 0.09 in probability, labels agree on ≥ 99.5 % (test_shipped_model.py)."""
    net = copy.deepcopy(model).eval()
    with torch.no_grad():
        for seq in net.modules():
            if not isinstance(seq, nn.Sequential):
                continue
            for i in range(len(seq) - 1):
                conv, bn = seq[i], seq[i + 1]
                if not (isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d)):
                    continue
                scale = bn.weight.double() / torch.sqrt(bn.running_var.double() + bn.eps)
                bias = conv.bias.double() if conv.bias is not None else torch.zeros_like(scale)
                folded = nn.Conv2d(conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride,
                                   conv.padding, conv.dilation, conv.groups, bias=True)
                folded.weight.copy_((conv.weight.double() * scale.view(-1, 1, 1, 1)).float())
                folded.bias.copy_((bn.bias.double() + (bias - bn.running_mean.double()) * scale).float())
                seq[i], seq[i + 1] = folded, nn.Identity()
    net.to(memory_format=torch.channels_last)
    net.channels_last = True
    return net


def predict_probabilities(model: SegNet, rgb: np.ndarray, device: str | torch.device = "cpu",
                          bf16: bool = False, flip_average: bool = True) -> np.ndarray:
    """Material probabilities (H, W, K) float32 of one uint8 RGB image (H, W, 3); the softmax is
    taken in float32 so rows sum to 1 within ~1e-6 even with bf16."""
    if np.ndim(rgb) != 3:
        raise SegNetError(f"expected one uint8 RGB image (H, W, 3), got shape {np.shape(rgb)}")
    model.to(device)
    logits = predict_logits(model, images_to_tensor(rgb, device), bf16=bf16, flip_average=flip_average)
    probs = torch.softmax(logits, dim=1)[0].permute(1, 2, 0)
    return np.ascontiguousarray(probs.cpu().numpy(), dtype=np.float32)


# ------------------------------------------------------------------------------------------------
# checkpoints


@dataclass(frozen=True)
class CheckpointMeta:
    """Plain metadata stored beside the weights (JSON-compatible values only)."""

    width: float
    n_classes: int
    class_names: tuple[str, ...]
    input_size: tuple[int, int]  # (H, W) the model was trained at
    training: dict = field(default_factory=dict)  # e.g. iterations, lr, seed, dataset, accuracy


def save_checkpoint(path: str | Path, model: SegNet, class_names: list[str] | tuple[str, ...],
                    input_size: tuple[int, int], training: dict | None = None, half: bool = False) -> Path:
    """Write the weights and metadata; ``half`` stores float tensors as float16 (half the file)."""
    path = Path(path)
    meta = CheckpointMeta(width=float(model.config.width), n_classes=model.config.n_classes,
                          class_names=tuple(str(n) for n in class_names),
                          input_size=(int(input_size[0]), int(input_size[1])), training=dict(training or {}))
    if len(meta.class_names) != meta.n_classes:
        raise CheckpointError(f"{len(meta.class_names)} class names for a {meta.n_classes}-class model")
    try:
        plain = json.loads(json.dumps(asdict(meta)))  # tuples -> lists; rejects non-plain values
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint metadata must be plain JSON values: {exc}") from exc
    state = {}
    for k, v in model.state_dict().items():
        v = v.detach().cpu().contiguous()
        state[k] = v.half() if half and v.is_floating_point() else v.clone()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "meta": plain, "state_dict": state},
               tmp)
    tmp.replace(path)  # never leave a half-written model behind
    return path


def _parse_meta(raw: object, path: Path) -> CheckpointMeta:
    try:
        meta = CheckpointMeta(width=float(raw["width"]), n_classes=int(raw["n_classes"]),
                              class_names=tuple(str(n) for n in raw["class_names"]),
                              input_size=(int(raw["input_size"][0]), int(raw["input_size"][1])),
                              training=dict(raw.get("training", {})))
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise CheckpointError(f"{path}: malformed checkpoint metadata ({exc!r})") from exc
    if len(meta.class_names) != meta.n_classes:
        raise CheckpointError(f"{path}: {len(meta.class_names)} class names for {meta.n_classes} classes")
    return meta


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu",
                    expected_classes: list[str] | tuple[str, ...] | None = None) -> tuple[SegNet, CheckpointMeta]:
    """The model (eval mode, float32) and its metadata. ``expected_classes``: the class names the
    caller's labels use (e.g. load_materials().names); a model trained on others is refused."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"model file {path} does not exist; train one with 'friction_walk train'")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for corrupt or foreign files
        why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(f"{path} is not a loadable SegNet checkpoint (corrupt, or holds Python objects: "
                              f"{why[:160]})") from exc
    if not isinstance(blob, dict) or blob.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not a {CHECKPOINT_FORMAT} checkpoint; save models with save_checkpoint")
    if blob.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"{path}: checkpoint version {blob.get('version')!r}, this code reads "
                              f"{CHECKPOINT_VERSION}; retrain or convert the model")
    meta = _parse_meta(blob.get("meta"), path)
    if expected_classes is not None and tuple(expected_classes) != meta.class_names:
        raise CheckpointError(f"{path} was trained on classes {list(meta.class_names)}, but "
                              f"{list(expected_classes)} are expected; retrain on the current materials table")
    try:
        model = SegNet(SegNetConfig(n_classes=meta.n_classes, width=meta.width))
    except SegNetError as exc:
        raise CheckpointError(f"{path}: {exc}") from exc
    state = blob.get("state_dict")
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise CheckpointError(f"{path}: 'state_dict' is not a dict of tensors")
    reference = model.state_dict()
    bad = sorted(set(reference) ^ set(state)) + sorted(
        k for k in set(reference) & set(state) if reference[k].shape != state[k].shape)
    if bad:
        raise CheckpointError(f"{path}: weights do not fit a width-{meta.width} {meta.n_classes}-class SegNet "
                              f"({len(bad)} mismatched tensors, e.g. {bad[0]})")
    model.load_state_dict({k: v.to(reference[k].dtype) for k, v in state.items()})
    model.to(device).eval()
    return model, meta
