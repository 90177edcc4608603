//! A reverse-mode tape over flat `f32` buffers. Each training step records the forward pass
//! as nodes (constants, parameters, operations); [`Tape::backward`] then walks the nodes in
//! reverse and each operation adds its inputs' gradients. Parameters are borrowed slices of
//! the flat parameter vector, and their gradients land in a flat vector of the same layout.

use std::borrow::Cow;

/// A node of a [`Tape`].
pub type Id = usize;

/// An operation's backward pass.
pub(crate) trait Backward: Send {
    /// Adds this node's contribution to its inputs' gradients, given the gradient `g` of its
    /// output `out`.
    fn backward(&self, out: Id, g: &[f32], cx: &mut Grads<'_, '_>);
}

enum Kind {
    Const,
    /// A slice of the flat parameter vector starting at `offset`.
    Param {
        offset: usize,
    },
    Op(Box<dyn Backward>),
}

/// The recorded forward pass of one step.
pub struct Tape<'a> {
    values: Vec<Cow<'a, [f32]>>,
    kinds: Vec<Kind>,
    wants: Vec<bool>,
}

impl Default for Tape<'_> {
    fn default() -> Self {
        Self::new()
    }
}

impl<'a> Tape<'a> {
    pub fn new() -> Self {
        Self {
            values: Vec::new(),
            kinds: Vec::new(),
            wants: Vec::new(),
        }
    }

    fn node(&mut self, value: Cow<'a, [f32]>, kind: Kind, wants: bool) -> Id {
        self.values.push(value);
        self.kinds.push(kind);
        self.wants.push(wants);
        self.values.len() - 1
    }

    /// A value no gradient flows into.
    pub fn constant(&mut self, value: Vec<f32>) -> Id {
        self.node(Cow::Owned(value), Kind::Const, false)
    }

    /// A borrowed value no gradient flows into.
    pub fn constant_ref(&mut self, value: &'a [f32]) -> Id {
        self.node(Cow::Borrowed(value), Kind::Const, false)
    }

    /// A parameter: `value` is the flat parameter vector's slice at `offset`.
    pub fn param(&mut self, value: &'a [f32], offset: usize) -> Id {
        self.node(Cow::Borrowed(value), Kind::Param { offset }, true)
    }

    /// An operation's output; it wants a gradient where any input does.
    pub(crate) fn push(
        &mut self,
        value: Vec<f32>,
        inputs: &[Id],
        op: impl Backward + 'static,
    ) -> Id {
        let wants = inputs.iter().any(|&i| self.wants[i]);
        self.node(Cow::Owned(value), Kind::Op(Box::new(op)), wants)
    }

    pub fn value(&self, id: Id) -> &[f32] {
        &self.values[id]
    }

    pub fn len(&self, id: Id) -> usize {
        self.values[id].len()
    }

    pub fn wants(&self, id: Id) -> bool {
        self.wants[id]
    }

    /// Back-propagates from the scalar `loss`, adding every parameter's gradient into
    /// `param_grads` (the flat parameter vector's layout).
    pub fn backward(&self, loss: Id, param_grads: &mut [f32]) {
        let mut grads: Vec<Option<Vec<f32>>> = (0..self.values.len()).map(|_| None).collect();
        grads[loss] = Some(vec![1.0; self.values[loss].len()]);
        let mut cx = Grads {
            values: &self.values,
            kinds: &self.kinds,
            wants: &self.wants,
            grads: &mut grads,
            params: param_grads,
        };
        for id in (0..=loss).rev() {
            if let Kind::Op(op) = &self.kinds[id]
                && let Some(g) = cx.grads[id].take()
            {
                op.backward(id, &g, &mut cx);
            }
        }
    }
}

/// What a backward pass reads and writes.
pub(crate) struct Grads<'t, 'a> {
    values: &'t [Cow<'a, [f32]>],
    kinds: &'t [Kind],
    wants: &'t [bool],
    grads: &'t mut [Option<Vec<f32>>],
    params: &'t mut [f32],
}

impl<'t> Grads<'t, '_> {
    /// A node's forward value.
    pub fn value(&self, id: Id) -> &'t [f32] {
        let values: &'t [Cow<'_, [f32]>] = self.values;
        &values[id]
    }

    /// The gradient of `id` to add into (zero at first use), or `None` where none is wanted.
    pub fn get(&mut self, id: Id) -> Option<&mut [f32]> {
        if !self.wants[id] {
            return None;
        }
        let len = self.values[id].len();
        match self.kinds[id] {
            Kind::Param { offset } => Some(&mut self.params[offset..offset + len]),
            _ => Some(self.grads[id].get_or_insert_with(|| vec![0.0; len])),
        }
    }

    /// Adds `g` (elementwise) into the gradient of `id`.
    pub fn add(&mut self, id: Id, g: &[f32]) {
        if let Some(d) = self.get(id) {
            for (d, g) in d.iter_mut().zip(g) {
                *d += g;
            }
        }
    }
}
