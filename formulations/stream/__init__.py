"""A stream of batches over a horizon of epochs (docs/model.md section 11).

- ``formulations.stream.model``: the epochs' batches, the moves, the flight energy of an
  epoch, trajectories and their cost ``J`` (``Stream``, ``StreamResult``);
- ``formulations.stream.nodes``: the batch cost ``S_h,e(q)`` at (epoch, position) nodes,
  solved once each, in parallel, optionally kept in a store (``Nodes``);
- ``formulations.stream.hindsight``: the certified hindsight optimum ``J*`` (every batch
  known in advance) by a lazy shortest-path search in the time-expanded grid;
- ``formulations.stream.policies``: the online policies (the past and the current batch only).
"""
