"""The trained writers that ship with the package, one folder each (``best/``, ``best_all_types/``):
``model.safetensors`` (the actor's weights) and ``config.json`` (what rebuilding and using the actor
needs, and its card: the command, seed, commit, machine and fidelity it was trained and measured with),
the layout of ``huggingface_hub``'s ``save_pretrained``.  Read by ``calligraphy.nets.pretrained``; no code here."""
