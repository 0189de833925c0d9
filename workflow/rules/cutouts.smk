# Cutout stacks (Contract 1) of the preselected objects, both bands on one grid.


rule cutouts:
    input:
        unpack(get_band_files),
        preselected="results/{release}/preselect/{tile}.ecsv",
        psf_blue=get_psf_blue,
        psf_red=get_psf_red,
    output:
        "results/{release}/cutouts/{tile}.h5",
    params:
        release_dir=get_release_dir_param,
        bands=get_bands_param,
        size=config["cutouts"]["size"],
    log:
        "logs/{release}/cutouts/{tile}.log",
    benchmark:
        "benchmarks/{release}/cutouts/{tile}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=20,
    group:
        "tile"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/cutouts.py"
