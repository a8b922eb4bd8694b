"""Planning the swarm in shards: each shard plans a part of it, against the others'
latest plans (the paper's costs couple vehicles only in pairs).

- ``assign``: which shard plans which vehicle (spatial, balanced, sticky).
- ``neighbours``: the other shards' latest plans, as paths for this tick.
- ``worker``: one shard's planner: a ShardTick in, a ShardPlan out (pure).
- ``planner``: ``ShardedPlanner``, the planner mission control flies with, over
  shards in this process (``LocalShards``: the virtual-time bench) or
- ``remote``: over planner-shard processes on Zenoh (``RemoteShards``), and
- ``service``: the ``groundstation planner-shard`` process.

One shard is today's centralized planner, exactly (same commands, same noise).
"""
