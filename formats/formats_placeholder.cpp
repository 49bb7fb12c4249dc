// placeholder until the container lands
