"""cranecat.session: one control session, whatever is on the other side of the PDOs.

    loop.py         run_loop: the cycle (outputs -> SlaveIO.exchange -> controller -> log),
                    used by `cranecat sim` (FirmwareIO) and `cranecat run` (EtherCatIO)
    bus_session.py  run_session: controller + scenario or joystick over an EtherCAT segment
"""
