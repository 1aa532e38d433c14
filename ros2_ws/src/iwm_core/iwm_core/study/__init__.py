"""Parameter studies: a spec's runs as kernel batches on a serial, local or remote Dask engine."""
