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
