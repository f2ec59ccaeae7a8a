"""
A toy study: the smallest complete study on the thymio_adapt core, as a template for a new one.

The task is trivial (bring a weight vector close to a target: fitness ``1 - mean squared
distance``), the learner is the core's random search
(:mod:`thymio_adapt.adapt.learners.random_search`) with the best memome kept. It uses the core for
everything else: config files found by name, resumable studies
(:func:`~thymio_adapt.running.execute.execute_study`), rosbag2 bags
(:class:`~thymio_adapt.bags.bagio.BagRecorder`) and the statistics kit. Registered with one line::

    from thymio_adapt import studies
    studies.register("toy", "toy_study.study")

after which ``thymio-adapt run toy.yaml``, ``analyze`` and ``rerun`` work on it.
"""
