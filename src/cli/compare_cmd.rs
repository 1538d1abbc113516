//! `aobake compare`: two maps, or every map two bake folders share, over the
//! covered texels (the library's [`aobake::compare`] does the statistics).

use anyhow::Context;

use super::args::CompareArgs;

pub(super) fn run(args: &CompareArgs) -> anyhow::Result<()> {
    use aobake::compare;
    // Two bake folders: every <name>.ao.exr present in both, masked by A's coverage.
    if args.a.is_dir() && args.b.is_dir() {
        return compare_folders(args);
    }
    let (a, aw, ah) = compare::read_map(&args.a)?;
    let (b, bw, bh) = compare::read_map(&args.b)?;
    compare::check_same_size(&args.a, (aw, ah), &args.b, (bw, bh))?;
    let mask = match &args.mask {
        Some(m) => {
            let (mask, mw, mh) = compare::read_mask(m)?;
            compare::check_same_size(&args.a, (aw, ah), m, (mw, mh))?;
            Some(mask)
        }
        None => None,
    };
    let stats = compare::compare(&a, &b, mask.as_deref())?;
    if let Some(d) = &args.diff {
        compare::write_diff_png(d, &a, &b, mask.as_deref(), aw, ah, stats.diff_scale())?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
    } else {
        println!("{stats}");
    }
    Ok(())
}

fn compare_folders(args: &CompareArgs) -> anyhow::Result<()> {
    use aobake::compare;
    let mut names: Vec<String> = std::fs::read_dir(&args.a)
        .with_context(|| format!("cannot list {}", args.a.display()))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".ao.exr") && args.b.join(n).is_file())
        .collect();
    names.sort();
    anyhow::ensure!(
        !names.is_empty(),
        "no <name>.ao.exr map is in both folders: {}, {}",
        args.a.display(),
        args.b.display()
    );
    let (mut all_a, mut all_b, mut all_mask) = (Vec::new(), Vec::new(), Vec::new());
    let mut per_map = serde_json::Map::new();
    for n in &names {
        let (pa, pb) = (args.a.join(n), args.b.join(n));
        let (a, aw, ah) = compare::read_map(&pa)?;
        let (b, bw, bh) = compare::read_map(&pb)?;
        compare::check_same_size(&pa, (aw, ah), &pb, (bw, bh))?;
        let mask_path = args.a.join(n.replace(".ao.exr", ".coverage.png"));
        let mask = if mask_path.is_file() {
            let (m, mw, mh) = compare::read_mask(&mask_path)?;
            compare::check_same_size(&pa, (aw, ah), &mask_path, (mw, mh))?;
            m
        } else {
            vec![true; a.len()]
        };
        if let Ok(s) = compare::compare(&a, &b, Some(&mask)) {
            if !args.json {
                println!(
                    "{n}: rmse {:.5}  mean signed {:+.5}  p99 {:.5}  max {:.5}  ({} texels)",
                    s.rmse, s.mean_signed, s.p99_abs, s.max_abs, s.texels
                );
            }
            per_map.insert(n.clone(), serde_json::to_value(&s)?);
        }
        all_a.extend(a);
        all_b.extend(b);
        all_mask.extend(mask);
    }
    let total = compare::compare(&all_a, &all_b, Some(&all_mask))?;
    if args.json {
        let v = serde_json::json!({ "total": total, "maps": per_map });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("all {} maps:\n{total}", names.len());
    }
    Ok(())
}
