"""ULog flight logs (the format PX4 writes; docs/logs.md): a streaming writer of our own
(`writer`) and the PX4-named topics a control tick fills (`topics`)."""
