"""A command's ``--help`` description from its module's docstring: the first paragraph,
whole sentences in one line (argparse rewraps it), never cut at the docstring's first
line break."""


def about(doc):
    paragraph = doc.strip().split("\n\n", 1)[0]
    return " ".join(paragraph.replace("``", "").split())
