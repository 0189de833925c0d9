# The PSF of every tile, both bands (field stars, or a user's model), over a chunk of tiles.
# The PSF-matching kernel (Section 2.1 a) is computed where it is used, in classification.


rule psf:
    input:
        detections=_manifest("detect"),
        user=get_user_psfs,
    output:
        "results/{release}/psf/_chunks/{chunk}.json",
    params:
        tiles=get_chunk_tiles,
        bands=get_bands_param,
        tile_files=get_chunk_tile_files,
        release_dir=get_release_dir_param,
        user=get_user_psf_patterns,
        options=config["psf"],
    log:
        "logs/{release}/psf/_chunks/{chunk}.log",
    benchmark:
        "benchmarks/{release}/psf/{chunk}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=chunk_runtime(5, 1),
    group:
        "chunk"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/psf.py"
