"""Foxglove: a live WebSocket view of the ROS graph, and bags that open in 3-D.

* :mod:`slipctl.foxglove.tfmsg` -- ``tf2_msgs/msg/TFMessage``: definition text, type
  hash and CDR, written here (there is no tf2_msgs wheel).
* :mod:`slipctl.foxglove.frames` -- odom -> base_link, odom -> terrain, transform chains.
* :mod:`slipctl.foxglove.rover_tree` -- any rover's transform tree and URDF from its rover
  file (``--rover``): every joint from /joint_states by name, n wheels.
* :mod:`slipctl.foxglove.scene` -- terrain mesh and wheel-contact arrows (numpy).
* :mod:`slipctl.foxglove.markers` -- those as visualization_msgs messages.
* :mod:`slipctl.foxglove.derived` -- the derived channels computed from the live topics.
* :mod:`slipctl.foxglove.server` -- the foxglove-sdk WebSocket server and its channels.
* :mod:`slipctl.foxglove.bridge` -- the ``foxglove_bridge`` node (``slipctl view``);
  its parameters in :mod:`slipctl.foxglove.bridge_params`.
* :mod:`slipctl.foxglove.layout` -- the Foxglove layout for a rover's n wheels.
* :mod:`slipctl.foxglove.enrich` -- ``slipctl bag enrich``.

See docs/foxglove.md.
"""
