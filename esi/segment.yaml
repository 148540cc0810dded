# The crane's whole EtherCAT segment (seed-facts §2, §10) — the bus `cranecat run` expects.
#
# `positions` lists every slave in the order a frame visits it (SOEM slave n = positions[n-1]):
# the Beckhoff control box first (EK1818 coupler, then the EL3255 on its E-bus; the EL9011
# end cap is passive and no slave), then OUTPUT_SLAVE on the coupler's second RJ45, then
# INPUT_SLAVE. Our two devices are named by their key in esi/slaves.yaml; third-party devices
# by a name from `third_party`, which describes them by identity, sync managers, mailbox and
# PDO layout as the vendor documents them. `signals` maps the seed's control-box channels to
# fields of a device's process image.
#
# `cranecat gen` validates this file against esi/slaves.yaml and generates the host layout of
# all positions (host/cranecat/pdo/generated_segment.py) and SII images of the third-party
# devices for the emulator (esi/generated/<name>.bin). `cranecat scan` and `cranecat run`
# compare the found bus with `positions`; `--segment bench` expects only `bench`.
#
# Schema (checked by `cranecat gen`; errors name file:line):
#   positions[]: key (C identifier), device (a third_party name; omitted: key is a device of
#     esi/slaves.yaml), signals {signal: {field, lost_when[] (bit fields that invalidate it)}}.
#   bench[]: keys of esi/slaves.yaml, in bus order.
#   third_party[]: name, description, vendor {id, name}, group {type, name}, product_code,
#     revision, eeprom_bytes (default 2048), config_data, sync_managers[] (as slaves.yaml),
#     mailbox {protocols [CoE..], coe [sdo, sdo_info, pdo_assign, pdo_config,
#     upload_at_startup, complete_access]} (mailbox sizes come from the mbox SMs),
#     txpdos[] / rxpdos[] (slaves.yaml PDOs; `subindex` on entries and bits gives the
#     vendor's object subindex), every PDO assigned to its `sm` by default.

positions:
  - key: box_coupler
    device: EK1818
    signals:
      auto_selector:      {field: ch3}
      manual_selector:    {field: ch4}
      button_right_front: {field: ch5}
      button_left_front:  {field: ch6}
      button_left:        {field: ch7}
      button_right:       {field: ch8}
      lamp_green:         {field: ch9}
      lamp_red:           {field: ch10}
  - key: box_analog
    device: EL3255
    signals:
      left_x:  {field: ch1_value, lost_when: [ch1_underrange, ch1_overrange, ch1_error]}
      left_y:  {field: ch2_value, lost_when: [ch2_underrange, ch2_overrange, ch2_error]}
      right_x: {field: ch3_value, lost_when: [ch3_underrange, ch3_overrange, ch3_error]}
      right_y: {field: ch4_value, lost_when: [ch4_underrange, ch4_overrange, ch4_error]}
  - key: output_slave
  - key: input_slave

bench: [output_slave, input_slave]

third_party:
  # EtherCAT coupler with 8 digital inputs (channels 1-8) and 4 digital outputs (9-12). No
  # microcontroller: the ESC runs in device emulation and has no mailbox. The vendor's ESI
  # gives every channel its own PDO (0x1A00.. -> 0x6000:01, 0x6010:01, ...); one PDO per
  # direction with one bit per channel puts the same bits on the wire.
  - name: EK1818
    description: "EK1818 EtherCAT Coupler (8 x DI 24 V DC, 4 x DO 24 V DC 0.5 A)"
    vendor: {id: 0x00000002, name: "Beckhoff Automation GmbH & Co. KG"}
    group: {type: SystemBk, name: "System Couplers"}
    product_code: 0x071A2C52
    revision: 0x00120000
    config_data: "0001"                 # 0x0140 no PDI, 0x0141 bit 0: device emulation
    sync_managers:
      - {index: 0, type: outputs, start: 0x0F00, control: 0x44, enable: 1}   # 1 byte, SM watchdog
      - {index: 1, type: inputs,  start: 0x1000, control: 0x00, enable: 1}
    rxpdos:
      - index: 0x1608
        name: "DO Outputs"
        sm: 0
        object: 0x7080
        entries:
          - name: outputs
            type: USINT
            bits:
              - {name: ch9,  bit: 0, description: "Output channel 9: green lamp"}
              - {name: ch10, bit: 1, description: "Output channel 10: red lamp"}
              - {name: ch11, bit: 2}
              - {name: ch12, bit: 3}
    txpdos:
      - index: 0x1A00
        name: "DI Inputs"
        sm: 1
        object: 0x6000
        entries:
          - name: inputs
            type: USINT
            bits:
              - {name: ch1, bit: 0}
              - {name: ch2, bit: 1}
              - {name: ch3, bit: 2, description: "Auto selector"}
              - {name: ch4, bit: 3, description: "Manual selector"}
              - {name: ch5, bit: 4, description: "Right-front joystick button"}
              - {name: ch6, bit: 5, description: "Left-front joystick button"}
              - {name: ch7, bit: 6, description: "Left joystick button"}
              - {name: ch8, bit: 7, description: "Right joystick button"}

  # 5-channel potentiometer input. Per channel the "AI Standard" TxPDO 0x1A00 + 2(n-1) maps
  # 0x60n0: the 16-bit status (underrange, overrange, limit 1/2, error, sync error, TxPDO
  # state, TxPDO toggle) and the INT value 0x60n0:11; SM3 assignment 0x1C13 = the five.
  - name: EL3255
    description: "EL3255 5-channel potentiometer measurement with sensor supply"
    vendor: {id: 0x00000002, name: "Beckhoff Automation GmbH & Co. KG"}
    group: {type: AnaIn, name: "Analog Input Terminals (EL3xxx)"}
    product_code: 0x0CB73052
    revision: 0x00170000
    config_data: "0500"                 # 0x0140 SPI PDI: a microcontroller runs the AL state machine
    sync_managers:
      - {index: 0, type: mbox_out, start: 0x1000, length: 128, control: 0x26, enable: 1}
      - {index: 1, type: mbox_in,  start: 0x1080, length: 128, control: 0x22, enable: 1}
      - {index: 2, type: outputs,  start: 0x1100, length: 0,   control: 0x24, enable: 0}
      - {index: 3, type: inputs,   start: 0x1180, control: 0x20, enable: 1}
    mailbox: {protocols: [CoE], coe: [sdo, sdo_info, pdo_assign, pdo_config]}
    txpdos:
      - index: 0x1A00
        name: "AI Standard Channel 1"
        sm: 3
        object: 0x6000
        entries:
          - name: ch1_status
            type: UINT
            bits:
              - {name: ch1_underrange, bit: 0, subindex: 0x01, description: "Value below measuring range"}
              - {name: ch1_overrange,  bit: 1, subindex: 0x02, description: "Measuring range exceeded"}
              - {name: ch1_limit1,     bit: 2, subindex: 0x03, type: BIT2, description: "0 off, 1 below, 2 above, 3 equal limit 1"}
              - {name: ch1_limit2,     bit: 4, subindex: 0x05, type: BIT2, description: "0 off, 1 below, 2 above, 3 equal limit 2"}
              - {name: ch1_error,      bit: 6, subindex: 0x07, description: "Data invalid (underrange, overrange, wire)"}
              - {name: ch1_sync_error, bit: 13, subindex: 0x0E, description: "DC: no new data at SYNC"}
              - {name: ch1_txpdo_state,  bit: 14, subindex: 0x0F, description: "1 = data of this TxPDO invalid"}
              - {name: ch1_txpdo_toggle, bit: 15, subindex: 0x10, description: "Toggles with every new sample"}
          - {name: ch1_value, type: INT, subindex: 0x11, description: "Wiper position, 0..32767 = 0..100 % of the supply"}
      - index: 0x1A02
        name: "AI Standard Channel 2"
        sm: 3
        object: 0x6010
        entries:
          - name: ch2_status
            type: UINT
            bits:
              - {name: ch2_underrange, bit: 0, subindex: 0x01}
              - {name: ch2_overrange,  bit: 1, subindex: 0x02}
              - {name: ch2_limit1,     bit: 2, subindex: 0x03, type: BIT2}
              - {name: ch2_limit2,     bit: 4, subindex: 0x05, type: BIT2}
              - {name: ch2_error,      bit: 6, subindex: 0x07}
              - {name: ch2_sync_error, bit: 13, subindex: 0x0E}
              - {name: ch2_txpdo_state,  bit: 14, subindex: 0x0F}
              - {name: ch2_txpdo_toggle, bit: 15, subindex: 0x10}
          - {name: ch2_value, type: INT, subindex: 0x11}
      - index: 0x1A04
        name: "AI Standard Channel 3"
        sm: 3
        object: 0x6020
        entries:
          - name: ch3_status
            type: UINT
            bits:
              - {name: ch3_underrange, bit: 0, subindex: 0x01}
              - {name: ch3_overrange,  bit: 1, subindex: 0x02}
              - {name: ch3_limit1,     bit: 2, subindex: 0x03, type: BIT2}
              - {name: ch3_limit2,     bit: 4, subindex: 0x05, type: BIT2}
              - {name: ch3_error,      bit: 6, subindex: 0x07}
              - {name: ch3_sync_error, bit: 13, subindex: 0x0E}
              - {name: ch3_txpdo_state,  bit: 14, subindex: 0x0F}
              - {name: ch3_txpdo_toggle, bit: 15, subindex: 0x10}
          - {name: ch3_value, type: INT, subindex: 0x11}
      - index: 0x1A06
        name: "AI Standard Channel 4"
        sm: 3
        object: 0x6030
        entries:
          - name: ch4_status
            type: UINT
            bits:
              - {name: ch4_underrange, bit: 0, subindex: 0x01}
              - {name: ch4_overrange,  bit: 1, subindex: 0x02}
              - {name: ch4_limit1,     bit: 2, subindex: 0x03, type: BIT2}
              - {name: ch4_limit2,     bit: 4, subindex: 0x05, type: BIT2}
              - {name: ch4_error,      bit: 6, subindex: 0x07}
              - {name: ch4_sync_error, bit: 13, subindex: 0x0E}
              - {name: ch4_txpdo_state,  bit: 14, subindex: 0x0F}
              - {name: ch4_txpdo_toggle, bit: 15, subindex: 0x10}
          - {name: ch4_value, type: INT, subindex: 0x11}
      - index: 0x1A08
        name: "AI Standard Channel 5"
        sm: 3
        object: 0x6040
        entries:
          - name: ch5_status
            type: UINT
            bits:
              - {name: ch5_underrange, bit: 0, subindex: 0x01}
              - {name: ch5_overrange,  bit: 1, subindex: 0x02}
              - {name: ch5_limit1,     bit: 2, subindex: 0x03, type: BIT2}
              - {name: ch5_limit2,     bit: 4, subindex: 0x05, type: BIT2}
              - {name: ch5_error,      bit: 6, subindex: 0x07}
              - {name: ch5_sync_error, bit: 13, subindex: 0x0E}
              - {name: ch5_txpdo_state,  bit: 14, subindex: 0x0F}
              - {name: ch5_txpdo_toggle, bit: 15, subindex: 0x10}
          - {name: ch5_value, type: INT, subindex: 0x11}
