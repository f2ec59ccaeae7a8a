"""
Running experiments: the batch runner, evaluation cycles, seeding, studies, the benchmark.

- :mod:`.runner`: the fast in-process batch runner (all robots in one process, one bag per run);
- :mod:`.evaluation`: one evaluation period (recovery + measured steps) for n robots;
- :mod:`.agents`: robot agents assembled from a configuration (runner and ROS nodes);
- :mod:`.seeding`: the seeded random streams (one per robot, one for the world);
- :mod:`.study`: experiment and study files; :mod:`.bench`: ``thymio-adapt bench``.

May import everything but ``ros`` (``bench`` imports it lazily for the graph measurement).
"""
