"""MSP serial bridge to MultiWii/Betaflight boards, a virtual MultiWii 2.4 board; node serial_bridge
and the virtual_board process.
"""
