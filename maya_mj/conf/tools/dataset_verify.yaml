# usage: python -m maya_mj.dataset verify DIR [repair=true] [workers=N]
# Checks every shard's CRCs and schema against the manifest's checksums and counts.

data: ???        # the dataset folder (also the first bare argument)
repair: false    # rewrite damaged shards without their bad records
workers: null    # processes that check shards (default: one a CPU for a large dataset)
