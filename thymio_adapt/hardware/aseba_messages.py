"""
The Aseba binary protocol as a node speaks it: message types and payload encodings.

Frames are ``uint16 payload length, uint16 source node, uint16 message type, payload``, little
endian; words are signed 16-bit (:func:`int16`), strings length-prefixed (:func:`aseba_string`).
Used by the fake robot's Aseba side (:mod:`.fake_aseba`).
"""

from __future__ import annotations

from typing import Any

# Aseba message types (aseba/common/consts.h)
MSG_DESCRIPTION = 0x9000
MSG_NAMED_VARIABLE_DESCRIPTION = 0x9001
MSG_LOCAL_EVENT_DESCRIPTION = 0x9002
MSG_NATIVE_FUNCTION_DESCRIPTION = 0x9003
MSG_VARIABLES = 0x9005
MSG_EXECUTION_STATE_CHANGED = 0x900A
MSG_NODE_PRESENT = 0x900C
MSG_DEVICE_INFO = 0x900D
MSG_GET_DESCRIPTION = 0xA000
MSG_SET_BYTECODE = 0xA001
MSG_RESET = 0xA002
MSG_RUN = 0xA003
MSG_PAUSE = 0xA004
MSG_STEP = 0xA005
MSG_STOP = 0xA006
MSG_GET_EXECUTION_STATE = 0xA007
MSG_GET_VARIABLES = 0xA00B
MSG_SET_VARIABLES = 0xA00C
MSG_GET_NODE_DESCRIPTION = 0xA010
MSG_LIST_NODES = 0xA011
MSG_GET_DEVICE_INFO = 0xA012
MSG_GET_NODE_DESCRIPTION_FRAGMENT = 0xA015

MSG_NAMES = {
    MSG_GET_DESCRIPTION: "GET_DESCRIPTION",
    MSG_SET_BYTECODE: "SET_BYTECODE",
    MSG_RESET: "RESET",
    MSG_RUN: "RUN",
    MSG_PAUSE: "PAUSE",
    MSG_STEP: "STEP",
    MSG_STOP: "STOP",
    MSG_GET_EXECUTION_STATE: "GET_EXECUTION_STATE",
    0xA008: "BREAKPOINT_SET",
    0xA009: "BREAKPOINT_CLEAR",
    0xA00A: "BREAKPOINT_CLEAR_ALL",
    MSG_GET_VARIABLES: "GET_VARIABLES",
    MSG_SET_VARIABLES: "SET_VARIABLES",
    0xA00D: "WRITE_BYTECODE",
    0xA00E: "REBOOT",
    0xA00F: "SUSPEND_TO_RAM",
    MSG_GET_NODE_DESCRIPTION: "GET_NODE_DESCRIPTION",
    MSG_LIST_NODES: "LIST_NODES",
    MSG_GET_DEVICE_INFO: "GET_DEVICE_INFO",
    0xA013: "SET_DEVICE_INFO",
    0xA014: "GET_CHANGED_VARIABLES",
    MSG_GET_NODE_DESCRIPTION_FRAGMENT: "GET_NODE_DESCRIPTION_FRAGMENT",
}

DEVICE_INFO_UUID = 1
DEVICE_INFO_NAME = 2
VM_STEP_BY_STEP_MASK = 0x2
MAX_VARIABLES_PER_MESSAGE = 257  # ASEBA_MAX_EVENT_ARG_COUNT - 1 (start word): payload <= 516 bytes


def int16(v: Any) -> int:
    """Return a Python number as a signed 16-bit word (wrapping like the robot's memory)."""
    v = int(round(float(v)))
    return ((v + 0x8000) & 0xFFFF) - 0x8000


def aseba_string(s: str) -> bytes:
    data = s.encode("utf-8")[:255]
    return bytes([len(data)]) + data
