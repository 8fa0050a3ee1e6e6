"""Sweeps: one variant, many variants, and their tables.

``single`` runs one variant (``simulate``); ``chunks`` turns a plan into batched ``Params`` and runs a
chunk; ``store`` keeps a sweep's folder (run record, atomic chunk files, lock, resume); ``runner``
holds ``sweep`` and ``sweep_config``; ``distributed`` runs chunks on dask; ``config`` reads TOML study
configurations; ``results`` names the metric columns and reads the tables back.
"""
