"""thymio_adapt: on-line evolution, individual and social learning for Thymio II swarms."""

__version__ = "0.1.0"
