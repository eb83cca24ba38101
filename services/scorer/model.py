"""PIGINet: plan, image, goal and init tokens through a transformer encoder to one score.

nanoGPT-style: `PigiConfig` holds every choice and `PigiNet(config)` builds the model from
it alone; `forward(batch, targets)` returns (logits, loss). The sentence embeddings of the
vocabulary live in a buffer (`text_table`), so the state dict carries them and a loaded
checkpoint needs no sentence encoder.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from itertools import pairwise

import torch
import torch.nn.functional as F
from torch import nn

from services.scorer.calibration import IDENTITY
from services.scorer.features import GOAL, INIT, OBJECT, PLAN, TEXT, VALUE
from services.scorer.images import build_image_encoder
from services.scorer.values import CLEARED_VALUE_DIM, SIZED_VALUE_DIM, VALUE_DIM
from services.scorer.vocab import SENTENCE_DIM, default_words


@dataclass
class PigiConfig:
    words: list[str] = field(default_factory=default_words)
    n_cameras: int = 1
    crop_size: int = 64
    d_model: int = 128
    n_layer: int = 3
    n_head: int = 4
    d_ff: int = 256
    dropout: float = 0.1
    max_len: int = 32  # Fridges (paper appendix); 56 for the larger Kitchens sets
    max_objects: int = 128  # object slots, used for identity when images are off
    image_encoder: str = "cnn"
    cnn_channels: tuple[int, ...] = (32, 64, 96, 128)
    use_images: bool = True
    use_init: bool = True
    use_values: bool = True
    part_parents: bool = False  # a door's or space's tokens carry its body (features.py)
    door_poses: bool = False  # init literals place each shut door's panel (literals.py)
    plan_values: bool = False  # plan tokens carry their objects' values (features.py)
    shuts: bool = False  # init literals name the doors in the goal item's way (passages.py)
    # init literals give every body, door and region its size (extents.py); value_dim
    # follows (values.SIZED_VALUE_DIM)
    sizes: bool = False
    # A pull's token carries its clearance: how near the handle's path comes to the open
    # doors beside it, given the plan's earlier pulls (door_arcs.py); value_dim follows
    # (values.CLEARED_VALUE_DIM)
    clearances: bool = False
    # Each object's image embedding plus an identity tag: two doors that look alike stay
    # two objects. Tags are shuffled per problem in training (`shuffled_tags`), so a tag
    # means "the same object as elsewhere in this sequence", never a particular object.
    object_ids: bool = False
    # Each problem's context (goal and init tokens) attends to itself alone and is encoded
    # once; plan tokens attend to their whole plan and to the context (`_prefix_layer`).
    # A problem's hundred plans then cost a few tokens each, not a whole sequence each.
    context_once: bool = False
    # A second head on each plan token: does the plan refine up to and including this
    # action? Trained from the labels' failing actions (`--step-loss`); scoring ignores it.
    step_head: bool = False
    # With context_once: a plan token attends to its own and the earlier actions alone
    # (and the context), so its output can say whether the plan refines up to it, and the
    # score is read at the last action, the one that sees the whole plan.
    plan_causal: bool = False
    # With plan_slots, a plan action's token is the mean of its elements (the action's
    # word, each argument's image, its values) plus a projection of the elements side by
    # side, each place in the list its own weights (`plan_slot_count` places; elements past
    # them are in the mean alone). The mean alone cannot tell `place(a, b)` from
    # `place(b, a)`, nor a door's angle from its panel's, except by the parts of the space
    # the encoders happen to use.
    plan_slots: bool = False
    context_slots: bool = False  # the same for goal and init literals, with weights of their own
    plan_slot_count: int = 8
    sentence_dim: int = SENTENCE_DIM
    value_dim: int = VALUE_DIM

    def __post_init__(self) -> None:
        if self.sizes:  # a size's flag and numbers follow the first VALUE_DIM (values.py)
            self.value_dim = SIZED_VALUE_DIM
        if self.clearances:  # a clearance's flag and number follow the sizes'
            self.value_dim = CLEARED_VALUE_DIM

    def to_dict(self) -> dict:
        d = asdict(self)
        d["cnn_channels"] = list(self.cnn_channels)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> PigiConfig:
        d = dict(d)
        d.setdefault("part_parents", False)  # checkpoints from before these options
        d.setdefault("object_ids", False)
        d.setdefault("door_poses", False)
        d.setdefault("plan_values", False)
        d.setdefault("shuts", False)
        d.setdefault("sizes", False)
        d.setdefault("clearances", False)
        d.setdefault("context_once", False)
        d.setdefault("step_head", False)
        d.setdefault("plan_causal", False)
        d.setdefault("plan_slots", False)
        d.setdefault("context_slots", False)
        d["cnn_channels"] = tuple(d.get("cnn_channels", (32, 64, 96, 128)))
        return cls(**d)


def sinusoidal(steps: torch.Tensor, dim: int) -> torch.Tensor:
    """Standard transformer sinusoidal encoding of integer positions: (..., dim)."""
    half = torch.arange(0, dim, 2, device=steps.device, dtype=torch.float32)
    freq = torch.exp(-math.log(10000.0) * half / dim)
    angles = steps.float().unsqueeze(-1) * freq
    pe = torch.zeros(*steps.shape, dim, device=steps.device)
    pe[..., 0::2] = torch.sin(angles)
    pe[..., 1::2] = torch.cos(angles)
    return pe


def shuffled_tags(
    slots: torch.Tensor, n_tags: int, generator: torch.Generator | None
) -> torch.Tensor:
    """Each problem's objects (a run of `slots` starting at 0) get distinct tags drawn at
    random from `n_tags`: training sees every assignment, so no tag is tied to a role."""
    out = slots.clone()
    starts = [*(slots == 0).nonzero().flatten().tolist(), len(slots)]
    for a, b in pairwise(starts):
        out[a:b] = torch.randperm(n_tags, generator=generator)[: b - a]
    return out


def attention_mask(ttype: torch.Tensor, n_head: int) -> torch.Tensor:
    """(B * n_head, T, T) bool, True = may not attend.

    Plan tokens see earlier (and their own) plan tokens and every goal and init token; goal
    and init tokens see every real token. Padding is never attended to.
    """
    _b, t = ttype.shape
    pos = torch.arange(t, device=ttype.device)
    is_plan = ttype == PLAN
    later = pos.view(1, 1, t) > pos.view(1, t, 1)
    blocked = is_plan.unsqueeze(2) & is_plan.unsqueeze(1) & later
    blocked = blocked | (ttype == 0).unsqueeze(1)
    return blocked.repeat_interleave(n_head, dim=0)


class PigiNet(nn.Module):
    def __init__(self, config: PigiConfig) -> None:
        super().__init__()
        self.config = c = config
        self.calibration = IDENTITY  # set by `load_model` from a fitted checkpoint
        if c.plan_causal and not c.context_once:
            raise ValueError("plan_causal: needs context_once (the plan's own attention)")
        d = c.d_model
        self.register_buffer("text_table", torch.zeros(len(c.words), c.sentence_dim))
        self.text_mlp = nn.Sequential(nn.Linear(c.sentence_dim, d), nn.ReLU())
        self.value_mlp = nn.Sequential(nn.Linear(c.value_dim, d), nn.ReLU())
        if c.use_images:
            self.image_encoder = build_image_encoder(c.image_encoder, c.cnn_channels)
            f = self.image_encoder.out_dim * c.n_cameras
            self.image_mlp = nn.Sequential(
                nn.Linear(f, d), nn.ReLU(), nn.Linear(d, d), nn.ReLU(), nn.Linear(d, d)
            )
            self.no_image = nn.Parameter(torch.zeros(d))
            if c.object_ids:
                # small, like the image embeddings it is added to (N(0, 1) swamps them)
                self.id_embedding = nn.Embedding(c.max_objects, d)
                nn.init.normal_(self.id_embedding.weight, std=0.1)
        else:
            self.slot_embedding = nn.Embedding(c.max_objects, d)
        self.pe_goal = nn.Parameter(torch.randn(d) * 0.02)
        self.pe_init = nn.Parameter(torch.randn(d) * 0.02)
        layer = nn.TransformerEncoderLayer(
            d, c.n_head, c.d_ff, c.dropout, batch_first=True, norm_first=True
        )
        self.transformer = nn.TransformerEncoder(
            layer, c.n_layer, norm=nn.LayerNorm(d), enable_nested_tensor=False
        )
        # zero at first: training starts from the mean tokens and adds what places say
        if c.plan_slots:
            self.plan_slot_proj = _zero_linear(c.plan_slot_count * d, d)
        if c.context_slots:
            self.context_slot_proj = _zero_linear(c.plan_slot_count * d, d)
        self.head = nn.Linear(d, 1)
        if c.step_head:
            self.step_head = nn.Linear(d, 1)

    def encode_objects(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """(O, d_model) embeddings of the batch's objects (from images, or slots)."""
        c = self.config
        if not c.use_images:
            return self.slot_embedding(batch["slots"].clamp(max=c.max_objects - 1))
        crops = batch["crops"]
        if crops.dtype == torch.uint8:  # (O, C, H, W, 3) as stored
            crops = crops.permute(0, 1, 4, 2, 3).float() / 255.0
        o, n_cam = crops.shape[:2]
        if o == 0:
            return torch.zeros(0, c.d_model, device=crops.device)
        feats = self.image_encoder(crops.reshape(o * n_cam, *crops.shape[2:]))
        emb = self.image_mlp(feats.reshape(o, -1))
        has = batch["has_image"].unsqueeze(1)
        emb = torch.where(has, emb, self.no_image.expand_as(emb))
        if c.object_ids:
            emb = emb + self.id_embedding(batch["slots"].clamp(max=c.max_objects - 1))
        return emb

    def element_tables(
        self, batch: dict[str, torch.Tensor], objects: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The embeddings a token's elements index, per kind: text, objects, values."""
        text = self.text_mlp(self.text_table)
        values = batch["values"][:, : self.config.value_dim]  # a model without sizes: VALUE_DIM
        d = self.config.d_model
        vals = self.value_mlp(values) if len(values) else values.new_zeros(0, d)
        return text, objects, vals

    def embed(
        self,
        kinds: torch.Tensor,
        index: torch.Tensor,
        ttype: torch.Tensor,
        steps: torch.Tensor | None,
        tables: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
    ) -> torch.Tensor:
        """(B, T, d_model) tokens: mean of element embeddings + positional encoding (plan
        steps sinusoidal; `steps` None for a context, which has no plan tokens)."""
        d = self.config.d_model
        flat_k, flat_i = kinds.reshape(-1), index.reshape(-1)
        emb = torch.zeros(flat_k.shape[0], d, device=kinds.device)
        for kind, table in zip((TEXT, OBJECT, VALUE), tables, strict=True):
            sel = flat_k == kind
            if sel.any():
                emb[sel] = table[flat_i[sel]]
        emb = emb.view(*kinds.shape, d)
        count = (kinds > 0).sum(-1, keepdim=True).clamp(min=1)
        x = emb.sum(2) / count
        if self.config.plan_slots:
            x = self._add_slots(x, emb, ttype == PLAN, self.plan_slot_proj)
        if self.config.context_slots:
            x = self._add_slots(x, emb, (ttype == GOAL) | (ttype == INIT), self.context_slot_proj)
        pe = torch.zeros_like(x) if steps is None else sinusoidal(steps, d)
        pe = pe * (ttype == PLAN).unsqueeze(-1)
        pe = pe + (ttype == GOAL).unsqueeze(-1) * self.pe_goal
        pe = pe + (ttype == INIT).unsqueeze(-1) * self.pe_init
        return x + pe

    def _add_slots(
        self, x: torch.Tensor, emb: torch.Tensor, chosen: torch.Tensor, proj: nn.Linear
    ) -> torch.Tensor:
        """`x` (B, T, d) plus, on the `chosen` tokens, `proj` of their elements (B, T, M,
        d) side by side, cut or padded with zeros (padding elements are zero already) to
        `plan_slot_count`. Where none is chosen (a context-once model embeds contexts and
        plans apart) nothing is projected."""
        if not chosen.any():
            return x
        n = self.config.plan_slot_count
        emb = emb[:, :, :n]
        if emb.shape[2] < n:
            emb = F.pad(emb, (0, 0, 0, n - emb.shape[2]))
        return x + proj(emb.reshape(*emb.shape[:2], -1)) * chosen.unsqueeze(-1)

    def tokens(self, batch: dict[str, torch.Tensor], objects: torch.Tensor) -> torch.Tensor:
        """(B, T, d_model) input tokens of a `collate` batch (its plans, or whole sequences)."""
        tables = self.element_tables(batch, objects)
        return self.embed(batch["kinds"], batch["index"], batch["ttype"], batch["steps"], tables)

    def encode_split(self, batch: dict[str, torch.Tensor], objects: torch.Tensor) -> torch.Tensor:
        """(B, Tp, d_model) plan outputs of a `collate_split` batch: the contexts through
        the layers once per problem, each plan's tokens beside its problem's context."""
        tables = self.element_tables(batch, objects)
        xc = self.embed(batch["ctx_kinds"], batch["ctx_index"], batch["ctx_ttype"], None, tables)
        xp = self.embed(batch["kinds"], batch["index"], batch["ttype"], batch["steps"], tables)
        ctx_real = batch["ctx_ttype"] > 0
        plan_real = batch["ttype"] > 0
        causal = self.config.plan_causal
        for layer in self.transformer.layers:
            xc, xp = _prefix_layer(layer, xc, xp, batch["problem"], ctx_real, plan_real, causal)
        return self.transformer.norm(xp)

    def forward(
        self,
        batch: dict[str, torch.Tensor],
        targets: torch.Tensor | None = None,
        pos_weight: float | None = None,
        objects: torch.Tensor | None = None,
        return_hidden: bool = False,
    ):
        """Logits (B,) of plan feasibility and the BCE loss when targets are given.

        `objects` reuses precomputed object embeddings (inference: once per problem).
        """
        if objects is None:
            objects = self.encode_objects(batch)
        if self.config.context_once:
            y = self.encode_split(batch, objects)
        else:
            x = self.tokens(batch, objects)
            mask = attention_mask(batch["ttype"], self.config.n_head)
            y = self.transformer(x, mask=mask)
        logits = self.head(readout(y, batch["ttype"], self.config.plan_causal)).squeeze(-1)
        loss = None if targets is None else bce_loss(logits, targets, pos_weight)
        if return_hidden:
            return logits, loss, y
        return logits, loss


def _zero_linear(n_in: int, n_out: int) -> nn.Linear:
    layer = nn.Linear(n_in, n_out)
    nn.init.zeros_(layer.weight)
    nn.init.zeros_(layer.bias)
    return layer


def readout(y: torch.Tensor, ttype: torch.Tensor, last: bool) -> torch.Tensor:
    """(B, d) the output a plan's score is read from: its first action's (which sees the
    whole plan), or with `last` its last action's (an empty plan: the first slot)."""
    if not last:
        return y[:, 0]
    ends = ((ttype == PLAN).sum(1) - 1).clamp(min=0)
    return y[torch.arange(len(y), device=y.device), ends]


def step_loss(model: PigiNet, hidden: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """BCE of the step head's logits on the plan tokens of `hidden` (B, T, d; a plan's
    actions first) against `step_targets` (B, longest plan), where they say anything."""
    logits = model.step_head(hidden[:, : targets.shape[1]]).squeeze(-1)
    known = targets >= 0
    if not known.any():
        return logits.sum() * 0.0  # keeps the graph: nothing to learn from in this batch
    return F.binary_cross_entropy_with_logits(logits[known], targets[known])


def bce_loss(
    logits: torch.Tensor, targets: torch.Tensor, pos_weight: float | None = None
) -> torch.Tensor:
    """Binary cross-entropy of feasibility logits, positives weighted by `pos_weight`."""
    weight = None if pos_weight is None else torch.tensor(pos_weight, device=logits.device)
    return F.binary_cross_entropy_with_logits(logits, targets, pos_weight=weight)


def _heads(x: torch.Tensor, n_head: int) -> torch.Tensor:
    b, t, d = x.shape
    return x.view(b, t, n_head, d // n_head).transpose(1, 2)


def _merge(x: torch.Tensor) -> torch.Tensor:
    b, h, t, e = x.shape
    return x.transpose(1, 2).reshape(b, t, h * e)


def _prefix_layer(
    layer: nn.TransformerEncoderLayer,
    xc: torch.Tensor,
    xp: torch.Tensor,
    problem: torch.Tensor,
    ctx_real: torch.Tensor,
    plan_real: torch.Tensor,
    causal: bool = False,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One pre-norm encoder layer, with `layer`'s weights, over contexts `xc` (P, Tc, d)
    that attend to their own real tokens, and plans `xp` (B, Tp, d) that attend to their
    problem's context and their own real tokens (`causal`: their own and earlier ones
    alone). Equal to `layer` on each plan's whole sequence with that mask, but a
    context's keys and values are computed once."""
    attn = layer.self_attn
    n = attn.num_heads
    w, b = attn.in_proj_weight.chunk(3), attn.in_proj_bias.chunk(3)
    hc, hp = layer.norm1(xc), layer.norm1(xp)
    qc, kc, vc = (_heads(F.linear(hc, wi, bi), n) for wi, bi in zip(w, b, strict=True))
    qp, kp, vp = (_heads(F.linear(hp, wi, bi), n) for wi, bi in zip(w, b, strict=True))
    drop = attn.dropout if layer.training else 0.0
    ac = F.scaled_dot_product_attention(
        qc, kc, vc, attn_mask=ctx_real[:, None, None, :], dropout_p=drop
    )
    keys = torch.cat([kc[problem], kp], 2)
    vals = torch.cat([vc[problem], vp], 2)
    allowed = torch.cat([ctx_real[problem], plan_real], 1)[:, None, None, :]
    if causal:
        tp = plan_real.shape[1]
        earlier = torch.ones(tp, tp, dtype=torch.bool, device=xp.device).tril()
        ctx_part = allowed[..., :-tp].expand(-1, -1, tp, -1)
        allowed = torch.cat([ctx_part, allowed[..., -tp:] & earlier], -1)
    ap = F.scaled_dot_product_attention(qp, keys, vals, attn_mask=allowed, dropout_p=drop)
    xc = xc + layer.dropout1(attn.out_proj(_merge(ac)))
    xp = xp + layer.dropout1(attn.out_proj(_merge(ap)))
    return xc + _feed_forward(layer, layer.norm2(xc)), xp + _feed_forward(layer, layer.norm2(xp))


def _feed_forward(layer: nn.TransformerEncoderLayer, h: torch.Tensor) -> torch.Tensor:
    return layer.dropout2(layer.linear2(layer.dropout(layer.activation(layer.linear1(h)))))
