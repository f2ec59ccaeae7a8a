"""
Exit codes the swarm's processes share.

A supervisor ends with them and the launcher, which reads the supervisor's verdict, ends the
whole run with the same ones.
"""

#: the run failed; its reason is printed (a supervisor's ``RESULT failed <reason>`` line)
EXIT_FAILED = 3
