"""Files: what mjcplan writes and reads (docs/design.md §10).

- :mod:`~mjcplan.files.planfile`: plan files (``.plan.npz``: arrays and a JSON header, versioned);
- :mod:`~mjcplan.files.logfile`: MCAP files written whole or not at all, and their reader;
- :mod:`~mjcplan.files.schemas`, :mod:`~mjcplan.files.foxglove_schemas`: every channel's schema;
- :mod:`~mjcplan.files.scene_entities`: MuJoCo geoms and forces as Foxglove scene primitives;
- :mod:`~mjcplan.files.replaylog`: a replay's log, sample by sample;
- :mod:`~mjcplan.files.mcapinspect`: a log's summary, the torque plot, CSV;
- :mod:`~mjcplan.files.render`: offscreen pictures (filmstrips, grasps, scenes).
"""
