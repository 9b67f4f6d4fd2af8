"""CRC-16/CCITT-FALSE (docs/protocol.md §2): poly 0x1021, init 0xFFFF, no reflection, xorout 0.

Check value: "123456789" → 0x29B1 (the catalogue of parametrised CRCs, CRC-16/IBM-3740).
"""
import crcmod.predefined

crc16 = crcmod.predefined.mkPredefinedCrcFun("crc-ccitt-false")
