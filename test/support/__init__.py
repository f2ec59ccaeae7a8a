"""Helpers the tests share: holds on running processes, waits on the graph, fakes, builders."""
