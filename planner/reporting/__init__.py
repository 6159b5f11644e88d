"""What a run leaves for its readers: the Parquet tables (:mod:`.tables`), figures (:mod:`.figures`),
``report.html`` (:mod:`.html`), ``manifest.json`` (:mod:`.manifest`), a sweep's report (:mod:`.sweep`)
and the exports into the formats real tools read (:mod:`.exports`)."""
