"""SMP's OS management group (group 0) on the board (docs/protocol.md §8.3): echo, reset,
MCUmgr parameters and OS/application info, as Zephyr's os_mgmt answers them.

``info`` maps the OS/application info format letters to this board's words; ``reset(
boot_mode)`` asks the board to reset once the answer has left (0: the active image, 1:
the bootloader) and says whether it can.
"""
from protocol import smp
from protocol.smp_server import BUFFER, BUFFERS, EINVAL, ENOTSUP, SmpError

GROUP = 0
ECHO, RESET, PARAMETERS, INFO = 0, 5, 6, 7
INFO_LETTERS = "snrvbmpio"          # kernel, node, release, version, build, machine, processor,
                                    # hardware platform, operating system ('a': all)


def handlers(info, reset):
    def echo(body):
        text = body.get("d")
        if not isinstance(text, str):
            raise SmpError(EINVAL, rsn="echo takes a string 'd'")
        return {"r": text}

    def reset_board(body):
        mode = body.get("boot_mode", 0)
        if mode not in (0, 1) or not reset(mode):
            raise SmpError(ENOTSUP, rsn=f"this board cannot reset into boot mode {mode}")
        return {}

    def parameters(body):
        return {"buf_size": BUFFER, "buf_count": BUFFERS}

    def os_info(body):
        wanted = body.get("format", "s")
        if not isinstance(wanted, str) or set(wanted) - set(INFO_LETTERS + "a"):
            raise SmpError(EINVAL, rsn=f"format letters are {INFO_LETTERS} and a")
        letters = INFO_LETTERS if "a" in wanted else [c for c in INFO_LETTERS if c in wanted]
        return {"output": " ".join(info[c] for c in letters if info.get(c))}

    return {(GROUP, ECHO, smp.WRITE): echo, (GROUP, RESET, smp.WRITE): reset_board,
            (GROUP, PARAMETERS, smp.READ): parameters, (GROUP, INFO, smp.READ): os_info}
