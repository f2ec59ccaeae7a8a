"""
rosbags' MCAP storage with each channel's ``topic_type_hash``, as Jazzy's rosbag2 writes it.

rosbags writes a channel's ``offered_qos_profiles`` only; rosbag2's MCAP plug-in also writes
``topic_type_hash``, the type's RIHS01 hash (rosbags computes it for the connection anyway), which
readers use to tell whether a recorded schema is the type a node has. Plugged into rosbags'
``Writer`` through its ``STORAGE_PLUGINS`` table, so everything else is rosbags' own.
May import rosbags and the standard library only.
"""

from __future__ import annotations

from io import BytesIO

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string

#: the channel metadata keys, in rosbag2's order
TYPE_HASH_KEY = "topic_type_hash"
QOS_KEY = "offered_qos_profiles"


class McapWriterWithTypeHash(McapWriter):
    """rosbags' ``McapWriter`` whose channels also carry ``topic_type_hash``."""

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        metadata = BytesIO()
        for key, value in ((QOS_KEY, offered_qos_profiles), (TYPE_HASH_KEY, connection.digest)):
            write_string(metadata, key)
            write_string(metadata, value)
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     connection.ext.serialization_format, metadata.getvalue()))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)


class BagWriter(Writer):
    """rosbags' ``Writer`` with :class:`McapWriterWithTypeHash` as its MCAP storage."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: McapWriterWithTypeHash}
