"""The board's own user interface: the 16×2 LCD and the four buttons, run from the main
loop (never from the tick).

- ``keys``: debouncing of the contacts' bouncing levels, and auto-repeat with
  acceleration on a held UP or DOWN;
- ``menu``: the screens (home, the menu and its pages) as a state machine fed with key
  events, rendering two lines of sixteen characters;
- ``display``: what the LCD shows, brought to what the menu renders a few characters a
  pass (the HD44780 takes 37-41 µs a character: a whole screen is more than a tick);
- ``panel``: the three together in the main loop, and the LCD_READ and BUTTON services.
"""
