"""Seed 001's fitness records packed straight to CDR are rosbags' own bytes, and read back."""

import dataclasses

import numpy as np
import pytest

from thymio_adapt.studies.seed001.exchange import EvaluationRecord
from thymio_adapt.bags.bagio import _time_msg, serialize, typestore
from thymio_adapt.studies.seed001.bag import (
    FITNESS_TYPE,
    NeatBagWriter,
    fitness_cdr,
    fitness_fields,
    read_neat_run,
)


def _records(rng, n):
    for k in range(n):
        name = "r" * int(rng.integers(0, 14))  # every padding the string can leave
        yield EvaluationRecord(
            robot=name,
            robot_index=k % 4,
            generation=int(rng.integers(0, 2**32)),
            individual=int(rng.integers(0, 2**32)),
            genome_key=int(rng.integers(-2**63, 2**63 - 1)),
            fitness=float(rng.normal() * 10.0),
            nodes=int(rng.integers(0, 2**32)),
            connections=int(rng.integers(0, 2**32)),
            species=int(rng.integers(-2**31, 2**31)),
            received=bool(rng.integers(0, 2)),
        )


def test_packed_cdr_is_the_serializer_s_bytes():
    rng = np.random.default_rng(0)
    T = typestore().types[FITNESS_TYPE]
    for rec in _records(rng, 400):
        evaluation = int(rng.integers(0, 2**32))
        t_ns = int(rng.integers(0, 2**31 * 10**9))
        max_fitness, rejected = float(rng.uniform(0, 20)), int(rng.integers(0, 2**32))
        msg = T(stamp=_time_msg(t_ns), **fitness_fields(rec, evaluation, max_fitness, rejected))
        assert fitness_cdr(rec, evaluation, t_ns, max_fitness, rejected) == serialize(msg)


def test_out_of_range_fields_are_refused():
    rec = next(_records(np.random.default_rng(1), 1))
    with pytest.raises(Exception):
        fitness_cdr(dataclasses.replace(rec, nodes=-1), 0, 0, 12.0)
    with pytest.raises(Exception):
        fitness_cdr(rec, 2**32, 0, 12.0)


def test_a_bag_of_packed_records_reads_back(tmp_path):
    rng = np.random.default_rng(2)
    recs = [dataclasses.replace(r, robot="epuck_0") for r in _records(rng, 50)]
    with NeatBagWriter(tmp_path / "bag", "name: x\n", {"robots": 1}) as w:
        for k, rec in enumerate(recs):
            w.write_fitness(rec, k, 0.5 * k, 12.0, rejected=k % 3)
    data = read_neat_run(tmp_path / "bag")
    assert len(data.fitness) == len(recs)
    for k, (row, rec) in enumerate(zip(data.fitness, recs)):
        assert row["fitness"] == rec.fitness and row["generation"] == rec.generation
        assert row["species"] == rec.species and bool(row["received"]) == rec.received
        assert row["evaluation"] == k and row["stamp"] == 0.5 * k
