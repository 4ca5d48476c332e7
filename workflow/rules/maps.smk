# maps rules (being written)


def maps_targets():
    return []
