# fidelity rules (being written)


def fidelity_targets():
    return []
