//! Every WGSL module parses and validates with naga, and every file is used.

#[test]
fn every_shader_module_validates() {
    for (name, _) in komorebi::shaders::MODULES {
        let src = komorebi::shaders::source(name);
        let module =
            naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
    }
}

#[test]
fn every_shader_file_is_in_a_module() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().to_string();
        if !name.ends_with(".wgsl") {
            continue;
        }
        assert!(komorebi::shaders::files().any(|f| f == name), "{name} is not registered in src/shaders.rs");
        assert!(
            komorebi::shaders::MODULES.iter().any(|(_, files)| files.contains(&name.as_str())),
            "{name} is in no module"
        );
    }
}

/// lavapipe (Mesa 22.3) "inlines" uniform-buffer values that reach a branch or a loop
/// bound: at every draw it compiles the shader again with the current values as
/// constants and never frees the old one (the leak of `passes::targets::Params`). Its
/// rule, from `nir_inline_uniforms`: a condition whose value comes only from constants and
/// uniform-buffer loads at constant offsets. So uniform buffers are allowed, as they are
/// read far faster there than storage buffers, but no condition may depend on them alone:
/// such a condition reads the storage view of the same data instead (`frame_branch`).
#[test]
fn no_condition_depends_only_on_a_uniform_buffer() {
    let mut found = Vec::new();
    for (name, _) in komorebi::shaders::MODULES {
        let src = komorebi::shaders::source(name);
        let module = naga::front::wgsl::parse_str(&src).unwrap();
        found.extend(uniform_only_conditions(&module, &src).into_iter().map(|c| format!("{name}: {c}")));
    }
    assert!(found.is_empty(), "conditions lavapipe would inline:\n{}", found.join("\n"));
}

/// The analysis catches the cases it exists for, and passes the ones it must.
#[test]
fn uniform_only_condition_analysis_finds_the_inlinable_cases() {
    let header = "struct U { n: u32, x: f32 };\n@group(0) @binding(0) var<uniform> u: U;\n\
                  @group(0) @binding(1) var<storage, read> s: U;\n";
    // Each case defines `f`, called by the entry point with its position where the
    // case takes one (`fn f(p: vec4<f32>)`), and the number of conditions to find.
    let cases = [
        // A loop bound on a uniform: the march's leak.
        ("fn f() -> f32 { var a = 0.0; for (var i = 0u; i < u.n; i++) { a += 1.0; } return a; }", 1),
        // Through a helper's argument, a local and a function result.
        ("fn g(k: u32) -> bool { return k > 2u; }\nfn f() -> f32 { var m = u.n; if (g(m)) { return 1.0; } return 0.0; }", 1),
        ("fn on() -> bool { return u.x > 0.0; }\nfn f() -> f32 { if (on()) { return 1.0; } return 0.0; }", 1),
        // The storage view, a per-invocation value and constants pass.
        ("fn f() -> f32 { var a = 0.0; for (var i = 0u; i < s.n; i++) { a += u.x; } return a; }", 0),
        ("fn f(p: vec4<f32>) -> f32 { if (p.x > u.x) { return 1.0; } return 0.0; }", 0),
        ("fn f() -> f32 { var a = 0.0; for (var i = 0; i < 4; i++) { a += u.x; } return a; }", 0),
        // Returns chosen by a per-invocation branch meet in a phi, which lavapipe does not follow.
        ("fn pick(k: f32) -> f32 { if (k > 0.5) { return 1.0; } return u.x; }\nfn f(p: vec4<f32>) -> f32 { if (pick(p.x) > 0.0) { return 1.0; } return 0.0; }", 0),
        // A uniform array indexed by a loop counter (the lights' loop) has no constant offset.
        ("struct L { m: mat4x4<f32>, s: vec4<f32> };\nstruct U2 { ls: array<L, 8> };\n@group(0) @binding(2) var<uniform> u2: U2;\nfn f() -> f32 { var a = 0.0; for (var k = 0u; k < s.n; k++) { if (u2.ls[k].s.x > 0.0) { a += 1.0; } } return a; }", 0),
    ];
    for (body, expected) in cases {
        let call = if body.contains("fn f(p") { "f(p)" } else { "f()" };
        let src = format!("{header}{body}\n@fragment fn main(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {{ return vec4<f32>({call}); }}");
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
        let found = uniform_only_conditions(&module, &src);
        assert_eq!(found.len(), expected, "{body}: {found:?}");
    }
}

/// What a value depends on: a uniform-buffer load; anything else that is not a constant
/// (an input, a texture, a storage buffer, a dynamic index); or a variable written more
/// than once, a phi once in SSA form.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Default)]
struct Source {
    uniform: bool,
    varying: bool,
    /// Lavapipe still inlines a loop bound compared with such a variable (a loop
    /// counter), but an index by one is no constant offset.
    dynamic: bool,
}

impl Source {
    const CONSTANT: Source = Source { uniform: false, varying: false, dynamic: false };
    const UNIFORM: Source = Source { uniform: true, varying: false, dynamic: false };
    const VARYING: Source = Source { uniform: false, varying: true, dynamic: false };

    fn or(self, o: Source) -> Source {
        Source {
            uniform: self.uniform || o.uniform,
            varying: self.varying || o.varying,
            dynamic: self.dynamic || o.dynamic,
        }
    }

    fn constant(self) -> bool {
        self == Source::CONSTANT
    }

    fn uniform_only(self) -> bool {
        self.uniform && !self.varying
    }
}

/// The conditions (if, switch, loop exit) of `module` that depend only on uniform
/// buffers and constants once lavapipe has inlined every call, each as "function:
/// `its line`". Each call is evaluated with its own arguments' sources, as inlining
/// would place it.
fn uniform_only_conditions(module: &naga::Module, src: &str) -> Vec<String> {
    let mut found = std::collections::BTreeSet::new();
    for e in &module.entry_points {
        let args = vec![Source::VARYING; e.function.arguments.len()];
        evaluate(module, src, &e.function, &args, &mut found);
    }
    found.into_iter().collect()
}

/// `f` called with `args`: the source of its result, and its uniform-only conditions
/// (and its callees') added to `found`.
fn evaluate(
    module: &naga::Module,
    src: &str,
    f: &naga::Function,
    args: &[Source],
    found: &mut std::collections::BTreeSet<String>,
) -> Source {
    // Calls by the handle of their result, and the locals written by a statement.
    let mut calls = std::collections::HashMap::new();
    let mut stores = Vec::new();
    walk(&f.body, &mut |st| match st {
        naga::Statement::Call { function, arguments, result: Some(r) } => {
            calls.insert(*r, (*function, arguments.clone()));
        }
        naga::Statement::Store { pointer, value } => {
            if let Some(v) = local_root(f, *pointer) {
                stores.push((v, *value));
            }
        }
        _ => {}
    });
    // A local written once, outside any branch or loop, holds that value in SSA form;
    // one written more often is a phi: dynamic, and varying if any value written is.
    // Iterate until that settles.
    let top_level: Vec<_> = f
        .body
        .iter()
        .filter_map(|st| match st {
            naga::Statement::Store { pointer, .. } => local_root(f, *pointer),
            _ => None,
        })
        .collect();
    let single = |v: &naga::Handle<naga::LocalVariable>| {
        stores.iter().filter(|(w, _)| w == v).count() == 1 && top_level.contains(v)
    };
    let mut written: std::collections::HashMap<_, Source> =
        stores.iter().map(|(v, _)| (*v, Source { dynamic: !single(v), ..Source::CONSTANT })).collect();
    let mut scratch = std::collections::BTreeSet::new();
    let mut settled = false;
    for _ in 0..32 {
        let sources = expression_sources(module, src, f, args, &written, &calls, &mut scratch);
        let mut next = written.clone();
        for (v, value) in &stores {
            let s = sources[value.index()];
            let w = next.get_mut(v).unwrap();
            *w = if single(v) { s } else { Source { varying: w.varying || s.varying, ..*w } };
        }
        settled = next == written;
        written = next;
        if settled {
            break;
        }
    }
    assert!(settled, "{}: the locals' sources did not settle", f.name.as_deref().unwrap_or("?"));
    let sources = expression_sources(module, src, f, args, &written, &calls, found);
    let mut result = Source::CONSTANT;
    let mut returns = 0;
    walk(&f.body, &mut |st| {
        let condition = match st {
            naga::Statement::If { condition, .. } => Some(*condition),
            naga::Statement::Switch { selector, .. } => Some(*selector),
            naga::Statement::Loop { break_if, .. } => *break_if,
            naga::Statement::Return { value: Some(v) } => {
                result = result.or(sources[v.index()]);
                returns += 1;
                None
            }
            naga::Statement::Call { function, arguments, result: None } => {
                let a: Vec<Source> = arguments.iter().map(|h| sources[h.index()]).collect();
                evaluate(module, src, &module.functions[*function], &a, found);
                None
            }
            _ => None,
        };
        if let Some(c) = condition.filter(|c| sources[c.index()].uniform_only()) {
            let line = f.expressions.get_span(c).location(src).line_number as usize;
            let text = src.lines().nth(line.saturating_sub(1)).unwrap_or("").trim();
            found.insert(format!("{}: `{text}`", f.name.as_deref().unwrap_or("?")));
        }
    });
    // Several returns meet in a phi, which lavapipe does not follow; a condition that
    // chose between them is checked where it stands.
    if returns > 1 {
        return Source { uniform: false, dynamic: true, ..result };
    }
    result
}

fn walk(block: &naga::Block, visit: &mut dyn FnMut(&naga::Statement)) {
    for st in block.iter() {
        visit(st);
        match st {
            naga::Statement::Block(b) => walk(b, visit),
            naga::Statement::If { accept, reject, .. } => {
                walk(accept, visit);
                walk(reject, visit);
            }
            naga::Statement::Switch { cases, .. } => cases.iter().for_each(|c| walk(&c.body, visit)),
            naga::Statement::Loop { body, continuing, .. } => {
                walk(body, visit);
                walk(continuing, visit);
            }
            _ => {}
        }
    }
}

/// The local variable a pointer expression points into, if any.
fn local_root(f: &naga::Function, mut e: naga::Handle<naga::Expression>) -> Option<naga::Handle<naga::LocalVariable>> {
    loop {
        match f.expressions[e] {
            naga::Expression::LocalVariable(v) => return Some(v),
            naga::Expression::Access { base, .. } | naga::Expression::AccessIndex { base, .. } => e = base,
            _ => return None,
        }
    }
}

type Calls = std::collections::HashMap<
    naga::Handle<naga::Expression>,
    (naga::Handle<naga::Function>, Vec<naga::Handle<naga::Expression>>),
>;

/// Each expression's [`Source`], in arena order (operands come first); a call's result
/// evaluates the callee with these arguments.
fn expression_sources(
    module: &naga::Module,
    src: &str,
    f: &naga::Function,
    args: &[Source],
    written: &std::collections::HashMap<naga::Handle<naga::LocalVariable>, Source>,
    calls: &Calls,
    found: &mut std::collections::BTreeSet<String>,
) -> Vec<Source> {
    use naga::Expression as E;
    let mut out: Vec<Source> = Vec::with_capacity(f.expressions.len());
    for (h, e) in f.expressions.iter() {
        let of = |h: &naga::Handle<naga::Expression>| out[h.index()];
        let all = |hs: &mut dyn Iterator<Item = naga::Handle<naga::Expression>>| {
            hs.fold(Source::CONSTANT, |acc, h| acc.or(out[h.index()]))
        };
        let s = match e {
            E::Literal(_) | E::Constant(_) | E::Override(_) | E::ZeroValue(_) => Source::CONSTANT,
            E::GlobalVariable(g) => match module.global_variables[*g].space {
                naga::AddressSpace::Uniform => Source::UNIFORM,
                _ => Source::VARYING,
            },
            E::LocalVariable(v) => match written.get(v) {
                Some(w) => *w,
                None => f.local_variables[*v].init.map_or(Source::CONSTANT, |i| of(&i)),
            },
            E::FunctionArgument(i) => args[*i as usize],
            E::CallResult(callee) => {
                let (_, arguments) = &calls[&h];
                let a: Vec<Source> = arguments.iter().map(|x| out[x.index()]).collect();
                evaluate(module, src, &module.functions[*callee], &a, found)
            }
            // A dynamic index is not a constant offset: never inlined.
            E::Access { base, index } => {
                let dynamic = Source { varying: !of(index).constant(), ..Source::CONSTANT };
                of(base).or(of(index)).or(dynamic)
            }
            E::AccessIndex { base, .. } => of(base),
            E::Load { pointer } => of(pointer),
            E::Splat { value, .. } => of(value),
            E::Swizzle { vector, .. } => of(vector),
            E::Compose { components, .. } => all(&mut components.iter().copied()),
            E::Unary { expr, .. } | E::As { expr, .. } => of(expr),
            E::Relational { argument, .. } => of(argument),
            E::Binary { left, right, .. } => of(left).or(of(right)),
            E::Select { condition, accept, reject } => of(condition).or(of(accept)).or(of(reject)),
            E::Math { arg, arg1, arg2, arg3, .. } => {
                all(&mut std::iter::once(*arg).chain([*arg1, *arg2, *arg3].into_iter().flatten()))
            }
            _ => Source::VARYING,
        };
        out.push(s);
    }
    out
}
