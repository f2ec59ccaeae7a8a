# How far a robot's social node has read the swarm (social node -> its engine, social/progress),
# published after every read that took messages: the engine's delivery barrier waits until
# `heard` reaches the swarm's sent count and it has received `forwarded` inbox messages.
uint64 heard               # swarm messages read so far (own echoes, rejects and junk included)
uint64 forwarded           # of those, passed to the engine on social/inbox/*
uint32 rejected            # rejects so far (the count the fitness records carry)
