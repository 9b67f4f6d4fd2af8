"""Device interfaces of the MTB MRS board (imports nothing of the project).

In the spirit of MicroPython's ``machine`` and Rust's embedded-hal: few, small device
interfaces (``hal.devices``), constants of the board (``hal.board``), and a ``Board``
holding one of each. Two backends implement them: the emulated board
(``emulator.board``) and, later, the serial agent link to real hardware.

One control tick is one exchange with the board (docs/protocol.md §6, AG_STEP): inputs are
sampled when the tick starts (``Adc.scan``, ``Buttons.read``), outputs are latched when
it ends (``Dac.write``, ``Watchdog.kick``); everything else (LCD, DataFlash, Nvm, Uart)
is a transaction of its own.
"""
from hal.board import *  # noqa: F401,F403
from hal.devices import *  # noqa: F401,F403
