"""A TFMessage read back through the bag tools' decoder (the one decoder of the CDR of
our TFMessage: the enriched bags and the bridge's socket carry it)."""

from __future__ import annotations

from slipctl.bag.decoding.decode import decoder_for, stamp_ns
from slipctl.foxglove import tfmsg


def decode_tf(data: bytes) -> list[tfmsg.Transform]:
    """The transforms of TFMessage CDR bytes; DecodeError for damaged bytes."""
    msg = decoder_for(tfmsg.TYPE_NAME, tfmsg.definition())(data)
    out = []
    for t in msg["transforms"]:
        tr, rot = t["transform"]["translation"], t["transform"]["rotation"]
        out.append(tfmsg.Transform(t["header"]["frame_id"], t["child_frame_id"],
                                   stamp_ns(t) or 0, (tr["x"], tr["y"], tr["z"]),
                                   (rot["x"], rot["y"], rot["z"], rot["w"])))
    return out


#: Transforms with edge cases (a stamp past 2^32 ns, a -0.0, a 1e-300, unequal name
#: lengths for the CDR padding) that the TF tests encode and read back.
SAMPLE = [
    tfmsg.Transform("odom", "base_link", 12_000_000_345, (1.5, -0.25, 0.125),
                    (0.0, 0.0, 0.6, 0.8)),
    tfmsg.Transform("base_link", "rocker_left", 7, (0.0, 0.22, 0.0),
                    (0.0, 0.0499792, 0.0, 0.9987503)),
    tfmsg.Transform("a", "bb_ccc", 0, (1e-300, -0.0, 3.0), (1.0, 0.0, 0.0, 0.0)),
]
