"""
The error a robot link raises when no Thymio answers, and the advice its messages give.

:class:`RobotUnavailable` is what every connect, read and write of the link raises when the
robot is not there (or stopped answering); the hints end its messages with what to check for
the backend that was tried.
"""


class RobotUnavailable(RuntimeError):
    """
    No Thymio answered (or it stopped answering).

    The message says what was tried and how to fix it.
    """


FAKE_HINT = "to dry-run without a robot: python -m thymio_adapt.hardware.fake_thymio --port 33333"
SERIAL_HINT = (
    "Check that the robot (or its wireless dongle) is plugged in and switched on, the port name "
    "(ls /dev/ttyACM*), that you may open it (group 'dialout'), and that no other program (Thymio "
    "Suite, its Device Manager, another HAL node) holds it; with Thymio Suite running use "
    "kind='tdm'"
)
ASEBA_TCP_HINT = (
    "Is the Aseba switch / Thymio simulator running and listening on that host and port? For a "
    "robot on USB use kind='thymiodirect-serial', through Thymio Suite use "
    "kind='tdm'; " + FAKE_HINT
)
TDM_HINT = (
    "Is Thymio Suite (which runs the Thymio Device Manager) running, with the robot switched on "
    "and listed? The TDM's TCP port is 8596 unless configured otherwise (python -m tdmclient list "
    "shows the robots); for a robot on USB without Thymio Suite use kind='thymiodirect-serial'"
)
