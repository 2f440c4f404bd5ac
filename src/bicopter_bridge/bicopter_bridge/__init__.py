"""MSP serial bridge to MultiWii/Betaflight flight boards: the serial link, the session, arming and
gain writes; node serial_bridge. The protocol itself is :mod:`bicopter_msp`.
"""
